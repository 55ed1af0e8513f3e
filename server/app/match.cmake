# rovdepth-match: one matcher on one rectified pair, disparity to PFM/PNG16, stage timing.
if(TARGET rovdepth_stereo)
  add_executable(rovdepth-match ${CMAKE_CURRENT_LIST_DIR}/match_main.cpp)
  # stereo_io reads and writes image files; rovdepth_stereo itself does not link imgcodecs.
  target_link_libraries(rovdepth-match PRIVATE rovdepth_stereo opencv_imgcodecs opencv_imgproc
    opencv_core rovdepth_command_line)
  set_target_properties(rovdepth-match PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
endif()
