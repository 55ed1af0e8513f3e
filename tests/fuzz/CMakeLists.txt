# libFuzzer targets, one per parser of outside input. Built only by a Clang build with
# ROVDEPTH_FUZZ=ON (tests/CMakeLists.txt skips this folder otherwise); tests/fuzz/run configures,
# builds and runs them. The libraries are already instrumented (top-level CMakeLists.txt); only
# these executables link libFuzzer's main.
function(rovdepth_fuzz name)
  cmake_parse_arguments(F "" "" "DEPS" ${ARGN})
  add_executable(${name}_fuzz ${name}_fuzz.cpp)
  target_link_libraries(${name}_fuzz PRIVATE ${F_DEPS})
  target_link_options(${name}_fuzz PRIVATE -fsanitize=fuzzer)
endfunction()

if(TARGET rovdepth_config)
  rovdepth_fuzz(config DEPS rovdepth_config)
  rovdepth_fuzz(schema DEPS rovdepth_config)
endif()
if(TARGET rovdepth_net)
  rovdepth_fuzz(http_request DEPS rovdepth_net)
  rovdepth_fuzz(access DEPS rovdepth_net)
endif()
if(TARGET rovdepth_sources)
  rovdepth_fuzz(can DEPS rovdepth_sources)
endif()
if(TARGET rovdepth_stereo)
  rovdepth_fuzz(disparity DEPS rovdepth_stereo opencv_imgcodecs)
endif()
