rovdepth_test(config config_test
  SOURCES json_schema_test.cpp rovdepth_config_test.cpp
  DEPS rovdepth_config)

# Our validator as a command, for the comparison with ajv (an independent implementation).
add_executable(config_schema_check schema_check_main.cpp)
target_link_libraries(config_schema_check PRIVATE rovdepth_config)

# Needs node and tests/node_modules (npm ci in tests/).
add_test(NAME config/ajv_schema COMMAND node --test ${CMAKE_CURRENT_SOURCE_DIR}/schema.test.mjs)
set_tests_properties(config/ajv_schema PROPERTIES ENVIRONMENT
  "ROVDEPTH_SOURCE_DIR=${ROVDEPTH_SOURCE_ROOT};ROVDEPTH_SCHEMA_CHECK=$<TARGET_FILE:config_schema_check>;ROVDEPTH_PRINT_PARAMS_SCHEMA=$<TARGET_FILE:print_params_schema>")

# The parameter registry held equal to the schema and to every Check() (issue 8 §1).
rovdepth_test(config parameter_registry_test SOURCES parameter_registry_test.cpp DEPS rovdepth_config)

# The generated REST schema as a file to read: `ninja -C build params-schema`.
add_executable(print_params_schema print_params_schema_main.cpp)
target_link_libraries(print_params_schema PRIVATE rovdepth_config)
add_custom_target(params-schema
  COMMAND print_params_schema ${ROVDEPTH_SOURCE_ROOT}/config/synthetic-dive.json > ${CMAKE_BINARY_DIR}/params.schema.json
  BYPRODUCTS ${CMAKE_BINARY_DIR}/params.schema.json
  COMMENT "Writing ${CMAKE_BINARY_DIR}/params.schema.json")

# shared/openapi.json is valid OpenAPI 3.1 and names every route; the response checker the
# integration tests use (tests/integration/openapi_check.mjs) works. Needs tests/node_modules.
add_test(NAME config/openapi COMMAND node --test ${CMAKE_CURRENT_SOURCE_DIR}/openapi.test.mjs)

# joints.type canopen, candump and fixed bound, written back and refused (issue 9).
rovdepth_test(config joints_config_test LABELS can SOURCES joints_config_test.cpp DEPS rovdepth_config)
rovdepth_test(config source_config_test LABELS replay SOURCES source_config_test.cpp DEPS rovdepth_config)

# A rig's cameras in OpenCV's or the photogrammetric model (issue 11 §1).
rovdepth_test(config camera_model_config_test SOURCES camera_model_config_test.cpp DEPS rovdepth_config)
