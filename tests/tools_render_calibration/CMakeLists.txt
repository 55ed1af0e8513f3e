# Runs the rovdepth-render-calibration binary itself: its files and their truth, bad input.
if(TARGET rovdepth-render-calibration)
  rovdepth_test(tools_render_calibration cli_test
    SOURCES render_calibration_cli_test.cpp
    DEPS rovdepth_app opencv_calib3d opencv_imgcodecs GTest::gmock)
  target_compile_definitions(tools_render_calibration_cli_test PRIVATE
    ROVDEPTH_RENDER_CALIBRATION_TOOL="$<TARGET_FILE:rovdepth-render-calibration>")
  add_dependencies(tools_render_calibration_cli_test rovdepth-render-calibration)
endif()
