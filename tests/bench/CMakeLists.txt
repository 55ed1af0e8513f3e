# rovdepth-bench: matching speed and memory at 1280x960 (ELAS vs OpenCV StereoSGBM).
# `cmake --build <build> --target bench` runs it in full; CTest only runs a --quick smoke pass.
if(TARGET rovdepth_stereo)
  add_executable(rovdepth-bench bench_main.cpp dive_frame.cpp)
  target_include_directories(rovdepth-bench PRIVATE ${ROVDEPTH_SOURCE_ROOT}/tests)
  target_link_libraries(rovdepth-bench PRIVATE rovdepth_stereo opencv_calib3d opencv_imgcodecs
    opencv_imgproc opencv_core)
  set_target_properties(rovdepth-bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
  target_compile_definitions(rovdepth-bench PRIVATE
    ROVDEPTH_BENCH_ARTIFACT_DIR="${CMAKE_BINARY_DIR}/artifacts/bench")
  if(TARGET rovdepth-match)
    target_compile_definitions(rovdepth-bench PRIVATE
      ROVDEPTH_BENCH_MATCH_TOOL="$<TARGET_FILE:rovdepth-match>")
    add_dependencies(rovdepth-bench rovdepth-match)
  else()
    target_compile_definitions(rovdepth-bench PRIVATE ROVDEPTH_BENCH_MATCH_TOOL="")
  endif()
  # The synthetic-dive input needs the sources module (and its camera/geometry dependencies) with
  # the dive's implementation, not only its header.
  if(TARGET rovdepth_sources AND EXISTS ${ROVDEPTH_SOURCE_ROOT}/server/sources/synthetic_dive.cpp)
    target_link_libraries(rovdepth-bench PRIVATE rovdepth_sources)
    target_compile_definitions(rovdepth-bench PRIVATE ROVDEPTH_BENCH_HAVE_SOURCES=1)
  endif()
  add_custom_target(bench
    COMMAND rovdepth-bench --out ${CMAKE_BINARY_DIR}/artifacts/bench
    DEPENDS rovdepth-bench
    USES_TERMINAL
    COMMENT "Timing ELAS and SGBM at 1280x960")
  add_test(NAME bench/quick
    COMMAND rovdepth-bench --quick --out ${CMAKE_BINARY_DIR}/artifacts/bench-quick)
  set_tests_properties(bench/quick PROPERTIES LABELS bench TIMEOUT 300
    ENVIRONMENT "ROVDEPTH_SOURCE_DIR=${ROVDEPTH_SOURCE_ROOT}")
endif()
