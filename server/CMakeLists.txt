# The command-line convention of every program (app/command_line.h): header-only on CLI11 and
# outside the module loop, so that the bench and tools built without rovdepth_app use it too.
add_library(rovdepth_command_line INTERFACE)
target_include_directories(rovdepth_command_line INTERFACE ${ROVDEPTH_SOURCE_ROOT}/server)
target_link_libraries(rovdepth_command_line INTERFACE CLI11::CLI11)
target_compile_definitions(rovdepth_command_line INTERFACE ROVDEPTH_VERSION="${PROJECT_VERSION}")

# Modules in dependency order: each may use only the ones listed before it.
foreach(module base geometry camera stereo depth sources pipeline config calibration net app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt AND (NOT ROVDEPTH_ONLY OR module IN_LIST ROVDEPTH_ONLY))
    add_subdirectory(${module})
  endif()
endforeach()
