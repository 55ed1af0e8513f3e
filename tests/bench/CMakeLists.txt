# rovdepth-bench: matching speed and memory at 1280x960 (ELAS vs OpenCV StereoSGBM).
# `cmake --build <build> --target bench` runs it in full; CTest only runs a --quick smoke pass.
# The synthetic-dive input comes from the sources module, so both modules must be configured.
if(TARGET rovdepth_stereo AND TARGET rovdepth_sources)
  add_executable(rovdepth-bench bench_main.cpp dive_frame.cpp)
  target_include_directories(rovdepth-bench PRIVATE ${ROVDEPTH_SOURCE_ROOT}/tests)
  target_link_libraries(rovdepth-bench PRIVATE rovdepth_stereo rovdepth_sources opencv_calib3d
    opencv_imgcodecs opencv_imgproc opencv_core rovdepth_command_line)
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
  # The CANopen joint reader: frames/s and frame-to-pose latency (issue 9).
  add_executable(rovdepth-can-bench can_bench_main.cpp)
  target_include_directories(rovdepth-can-bench PRIVATE ${ROVDEPTH_SOURCE_ROOT}/tests)
  target_link_libraries(rovdepth-can-bench PRIVATE rovdepth_sources rovdepth_command_line)
  set_target_properties(rovdepth-can-bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
  # The GigE source on two fake cameras (issue 9 §2), in a network namespace of its own; it
  # prints a line and exits 0 where the namespace or the fake camera cannot be had.
  add_executable(rovdepth-gige-bench gige_bench_main.cpp)
  target_include_directories(rovdepth-gige-bench PRIVATE ${ROVDEPTH_SOURCE_ROOT}/tests)
  target_link_libraries(rovdepth-gige-bench PRIVATE rovdepth_sources rovdepth_command_line)
  set_target_properties(rovdepth-gige-bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
  # Both calibration methods against OpenCV on opencv-doc's pairs (issue 11 §5).
  set(calibration_bench "")
  if(TARGET rovdepth_calibration)
    add_executable(rovdepth-calibration-bench calibration_bench_main.cpp)
    target_include_directories(rovdepth-calibration-bench PRIVATE ${ROVDEPTH_SOURCE_ROOT}/tests)
    target_link_libraries(rovdepth-calibration-bench PRIVATE rovdepth_calibration opencv_imgcodecs
      opencv_imgproc opencv_calib3d rovdepth_command_line)
    set_target_properties(rovdepth-calibration-bench PROPERTIES
      RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
    set(calibration_bench COMMAND rovdepth-calibration-bench)
  endif()
  # Both calibration methods against rendered views with known truth (issue 11 §5), when the
  # calibration library is configured.
  set(calibration_bench_command "")
  set(calibration_bench_depends "")
  if(TARGET rovdepth_calibration AND TARGET rovdepth_app)
    add_executable(rovdepth-calibration-accuracy calibration_accuracy_main.cpp)
    target_link_libraries(rovdepth-calibration-accuracy PRIVATE rovdepth_calibration
      rovdepth_app opencv_imgcodecs opencv_imgproc rovdepth_command_line)
    set_target_properties(rovdepth-calibration-accuracy PROPERTIES
      RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
    target_compile_definitions(rovdepth-calibration-accuracy PRIVATE
      ROVDEPTH_CALIBRATION_ARTIFACT_DIR="${CMAKE_BINARY_DIR}/artifacts/calibration-accuracy")
    set(calibration_bench_command
      COMMAND rovdepth-calibration-accuracy --dive
      COMMAND rovdepth-calibration-accuracy --dive --truth-model photogrammetric)
    set(calibration_bench_depends rovdepth-calibration-accuracy)
    # A generous pass/fail once per lens model: 15 views at k1 0 and -0.28, each method within a
    # few times the issue's targets on views rendered through its own camera model; and the dive
    # run end to end, its depth RMSE with the calibration of the lens's own model within 10 % of
    # the true rig's per range (the program's --check).
    foreach(truth_model opencv photogrammetric)
      add_test(NAME bench/calibration_dive_${truth_model}
        COMMAND rovdepth-calibration-accuracy --views 15 --k1 0,-0.28 --dive --check
          --truth-model ${truth_model}
          --out ${CMAKE_BINARY_DIR}/artifacts/calibration-dive-${truth_model})
      set_tests_properties(bench/calibration_dive_${truth_model} PROPERTIES
        LABELS "bench;accuracy" TIMEOUT 600)
    endforeach()
  endif()
  # The live pipeline end to end on the real server, beside ELAS and SGBM alone and a scaling
  # table (issue 12); needs the server binary, which it runs on loopback.
  set(pipeline_bench_command "")
  set(pipeline_bench_depends "")
  if(TARGET rovdepth)
    add_executable(rovdepth-pipeline-bench pipeline_bench_main.cpp dive_frame.cpp)
    target_include_directories(rovdepth-pipeline-bench PRIVATE ${ROVDEPTH_SOURCE_ROOT}/tests)
    target_link_libraries(rovdepth-pipeline-bench PRIVATE rovdepth_stereo rovdepth_sources
      opencv_calib3d opencv_imgcodecs opencv_imgproc opencv_core nlohmann_json::nlohmann_json
      rovdepth_command_line)
    set_target_properties(rovdepth-pipeline-bench PROPERTIES
      RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
    target_compile_definitions(rovdepth-pipeline-bench PRIVATE
      ROVDEPTH_BENCH_ARTIFACT_DIR="${CMAKE_BINARY_DIR}/artifacts/bench"
      ROVDEPTH_PIPELINE_BENCH_SERVER="$<TARGET_FILE:rovdepth>")
    add_dependencies(rovdepth-pipeline-bench rovdepth)
    set(pipeline_bench_command
      COMMAND rovdepth-pipeline-bench --out ${CMAKE_BINARY_DIR}/artifacts/bench)
    set(pipeline_bench_depends rovdepth-pipeline-bench)
    # Sanity only (frames arrive, fps > 1, p50 < 2 s, the server stops cleanly): the targets are
    # printed, never asserted.
    add_test(NAME bench/pipeline_quick
      COMMAND rovdepth-pipeline-bench --quick
        --out ${CMAKE_BINARY_DIR}/artifacts/bench-pipeline-quick)
    set_tests_properties(bench/pipeline_quick PROPERTIES LABELS "bench;timing" RUN_SERIAL TRUE
      TIMEOUT 180)
  endif()
  add_custom_target(bench
    COMMAND rovdepth-bench --out ${CMAKE_BINARY_DIR}/artifacts/bench
    COMMAND rovdepth-can-bench
    ${calibration_bench}
    COMMAND ${CMAKE_COMMAND} -E env GIGE_SKIP_CODE=0
            ${ROVDEPTH_SOURCE_ROOT}/tests/support/in_gige_namespace.sh
            $<TARGET_FILE:rovdepth-gige-bench>
    ${calibration_bench_command}
    ${pipeline_bench_command}
    DEPENDS rovdepth-bench rovdepth-can-bench rovdepth-gige-bench
            ${calibration_bench_depends} ${pipeline_bench_depends}
    USES_TERMINAL
    COMMENT "Timing ELAS and SGBM at 1280x960")
  add_test(NAME bench/quick
    COMMAND rovdepth-bench --quick --out ${CMAKE_BINARY_DIR}/artifacts/bench-quick)
  set_tests_properties(bench/quick PROPERTIES LABELS bench TIMEOUT 300
    ENVIRONMENT "ROVDEPTH_SOURCE_DIR=${ROVDEPTH_SOURCE_ROOT}")
endif()
# rovdepth-cloud-bench: bytes and encode CPU of the point-cloud message on the dive (the figures
# of shared/cloud.md); needs the whole server chain.
if(TARGET rovdepth_app)
  add_executable(rovdepth-cloud-bench cloud_bench_main.cpp)
  target_link_libraries(rovdepth-cloud-bench PRIVATE rovdepth_app rovdepth_command_line)
  set_target_properties(rovdepth-cloud-bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
endif()
