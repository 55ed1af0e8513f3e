# Modules in dependency order: each may use only the ones listed before it.
foreach(module base geometry camera stereo depth sources pipeline config net app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt AND (NOT ROVDEPTH_ONLY OR module IN_LIST ROVDEPTH_ONLY))
    add_subdirectory(${module})
  endif()
endforeach()
