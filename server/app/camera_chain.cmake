# rovdepth-camera-chain: the camera-to-arm chain of the paper's section 5 (eq. 5-9) from the four
# measured transforms; prints housing_from_camera / base_from_camera for the rig config.
if(TARGET rovdepth_geometry)
  add_executable(rovdepth-camera-chain ${CMAKE_CURRENT_LIST_DIR}/camera_chain_main.cpp)
  target_link_libraries(rovdepth-camera-chain PRIVATE rovdepth_geometry
    nlohmann_json::nlohmann_json rovdepth_command_line)
  set_target_properties(rovdepth-camera-chain PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
else()
  message(STATUS "rovdepth-camera-chain not built: add geometry to ROVDEPTH_ONLY")
endif()
