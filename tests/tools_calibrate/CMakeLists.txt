# Runs the rovdepth-calibrate binary itself on images rendered by the test and on opencv-doc's
# pairs (skipped where absent), and hands its exterior orientation to rovdepth-camera-chain.
if(TARGET rovdepth-calibrate AND TARGET rovdepth-camera-chain)
  rovdepth_test(tools_calibrate cli_test
    SOURCES calibrate_cli_test.cpp
    DEPS rovdepth_config opencv_imgcodecs opencv_imgproc opencv_calib3d nlohmann_json::nlohmann_json
         GTest::gmock)
  target_compile_definitions(tools_calibrate_cli_test PRIVATE
    ROVDEPTH_CALIBRATE_TOOL="$<TARGET_FILE:rovdepth-calibrate>"
    ROVDEPTH_CAMERA_CHAIN_TOOL="$<TARGET_FILE:rovdepth-camera-chain>")
  add_dependencies(tools_calibrate_cli_test rovdepth-calibrate rovdepth-camera-chain)
endif()
