# rovdepth-render-calibration: a chessboard rendered at varied poses through a rig's exact model,
# with ground_truth.json, to check calibrations against known truth (issue 11 §3).
add_executable(rovdepth-render-calibration ${CMAKE_CURRENT_LIST_DIR}/render_calibration_main.cpp)
target_link_libraries(rovdepth-render-calibration PRIVATE rovdepth_app rovdepth_command_line
  opencv_imgcodecs)
set_target_properties(rovdepth-render-calibration PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
