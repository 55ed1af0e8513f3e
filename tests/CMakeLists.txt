# Every tests/<suite>/ with a CMakeLists.txt is a suite (unit suites mirror server/ modules;
# integration, browser and bench are HTTP-level, headless-Chromium and benchmark suites).
# fuzz holds libFuzzer targets: only a Clang build with ROVDEPTH_FUZZ=ON (tests/fuzz/run) has it.
file(GLOB suite_dirs LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT suite_dirs)
foreach(suite ${suite_dirs})
  if(suite STREQUAL "fuzz" AND NOT ROVDEPTH_FUZZ)
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${suite}/CMakeLists.txt AND (NOT ROVDEPTH_ONLY OR suite IN_LIST ROVDEPTH_ONLY))
    add_subdirectory(${suite})
  endif()
endforeach()
