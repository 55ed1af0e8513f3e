# rovdepth-calibrate: a camera or stereo pair calibrated from images of a planar target
# (issue 11 §3; server/calibration), written as JSON with the rig in the config's shape.
if(TARGET rovdepth_calibration)
  add_executable(rovdepth-calibrate ${CMAKE_CURRENT_LIST_DIR}/calibrate_main.cpp)
  target_link_libraries(rovdepth-calibrate PRIVATE rovdepth_calibration rovdepth_config
    opencv_imgcodecs nlohmann_json::nlohmann_json rovdepth_command_line)
  set_target_properties(rovdepth-calibrate PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
else()
  message(STATUS "rovdepth-calibrate not built: add calibration to ROVDEPTH_ONLY")
endif()
