# The composition root: wiring shared by the server and the tools, then the executables.
rovdepth_module(app
  SOURCES composition.cpp control_service.cpp layout_store.cpp pipeline_backend.cpp evaluation.cpp
          recorder.cpp calibration_service.cpp rig_file.cpp
  DEPS rovdepth_config rovdepth_pipeline rovdepth_net rovdepth_sources rovdepth_stereo
       rovdepth_calibration opencv_imgcodecs)

add_executable(rovdepth main.cpp)
target_link_libraries(rovdepth PRIVATE rovdepth_app rovdepth_command_line)
set_target_properties(rovdepth PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

# Command-line tools contributed by modules live in *.cmake fragments beside this file.
file(GLOB tool_fragments CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(fragment ${tool_fragments})
  include(${fragment})
endforeach()
