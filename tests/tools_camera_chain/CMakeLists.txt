# Runs the rovdepth-camera-chain binary itself on files the tests write (known answer, bad input).
if(TARGET rovdepth-camera-chain)
  rovdepth_test(tools_camera_chain cli_test
    SOURCES camera_chain_cli_test.cpp
    DEPS rovdepth_geometry nlohmann_json::nlohmann_json GTest::gmock)
  target_compile_definitions(tools_camera_chain_cli_test PRIVATE
    ROVDEPTH_CAMERA_CHAIN_TOOL="$<TARGET_FILE:rovdepth-camera-chain>")
  add_dependencies(tools_camera_chain_cli_test rovdepth-camera-chain)
endif()
