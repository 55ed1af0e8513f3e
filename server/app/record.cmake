# rovdepth-record: records a config's stereo and joint inputs to a folder (no matching), and
# rovdepth-replay: measures a recording frame by frame, every pair, for evaluation.
if(TARGET rovdepth_app)
  foreach(tool record replay)
    add_executable(rovdepth-${tool} ${CMAKE_CURRENT_LIST_DIR}/${tool}_main.cpp)
    target_link_libraries(rovdepth-${tool} PRIVATE rovdepth_app rovdepth_command_line)
    set_target_properties(rovdepth-${tool} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
  endforeach()
endif()
