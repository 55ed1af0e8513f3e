# HTTP-level tests of the real server binary with node's test runner (Node 20: fetch, http,
# jpeg-js and pngjs from tests/node_modules; `cd tests && npm ci` installs them). The binary
# is started on 127.0.0.1 port 0 by server.mjs; ROVDEPTH_CONFIG, if set, is passed on.
if(TARGET rovdepth)
  # The dive's exact nearest-surface distance at the poses the server reports (see the file).
  add_executable(integration_dive_truth dive_truth_main.cpp)
  target_link_libraries(integration_dive_truth PRIVATE rovdepth_app)
  find_program(NODE_EXECUTABLE node REQUIRED)
  add_test(NAME integration/http
    COMMAND ${NODE_EXECUTABLE} --test --test-reporter=spec ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(integration/http PROPERTIES
    ENVIRONMENT "ROVDEPTH_BIN=$<TARGET_FILE:rovdepth>;DIVE_TRUTH_BIN=$<TARGET_FILE:integration_dive_truth>"
    TIMEOUT 300
    # It bounds the glass-to-browser latency (p95 < 1 s): run alone, like the unit "timing"
    # cases, since a full-size dive render beside it on two cores doubles the latency.
    LABELS "integration;timing"
    RUN_SERIAL TRUE)
endif()
