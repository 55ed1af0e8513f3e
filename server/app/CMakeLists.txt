# Command-line tools contributed by modules live in *.cmake fragments beside this file.
file(GLOB tool_fragments CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(fragment ${tool_fragments})
  include(${fragment})
endforeach()
