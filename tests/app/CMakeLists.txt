# The evaluation of the paper's section 6.1 (app/evaluation.h) and its tool rovdepth-evaluate.

# Options, formulas, table, CSV and plot on hand-made reports: fast, a unit test.
rovdepth_test(app evaluation_test SOURCES evaluation_test.cpp DEPS rovdepth_app opencv_imgcodecs)

# End-to-end accuracy on the synthetic dive, SGBM and ELAS. It renders and ray casts 1.2 Mpx and
# matches four frames: about half a minute in a release build, too slow for the sanitizer (Debug)
# build, so it is one plain CTest test labelled "accuracy" (all its cases in one process, which
# shares the rendered dive between the matchers) instead of discovered "unit" cases.
add_executable(app_evaluation_accuracy evaluation_accuracy_test.cpp)
target_link_libraries(app_evaluation_accuracy PRIVATE rovdepth_app GTest::gtest GTest::gtest_main)
add_test(NAME app/evaluation_accuracy COMMAND app_evaluation_accuracy)
set_tests_properties(app/evaluation_accuracy PROPERTIES LABELS accuracy TIMEOUT 900
  ENVIRONMENT "ROVDEPTH_SOURCE_DIR=${ROVDEPTH_SOURCE_ROOT}")

if(TARGET rovdepth-evaluate)
  # The tool's command line: --help, and bad arguments exit 2 before anything is rendered.
  rovdepth_test(app evaluate_cli_test SOURCES evaluate_cli_test.cpp DEPS rovdepth_app)
  target_compile_definitions(app_evaluate_cli_test PRIVATE
    ROVDEPTH_EVALUATE_TOOL="$<TARGET_FILE:rovdepth-evaluate>")
  add_dependencies(app_evaluate_cli_test rovdepth-evaluate)
  # One real run: exits 0 and writes the CSV (a line per bin) and the PNG.
  add_test(NAME app/evaluate_tool_one_frame
    COMMAND ${CMAKE_COMMAND} -DTOOL=$<TARGET_FILE:rovdepth-evaluate>
      -DOUT=${CMAKE_CURRENT_BINARY_DIR}/evaluate-one-frame -P ${CMAKE_CURRENT_SOURCE_DIR}/run_evaluate_tool.cmake)
  set_tests_properties(app/evaluate_tool_one_frame PROPERTIES LABELS accuracy TIMEOUT 600)
endif()

# The Calibrate window's coverage grid and stillness (app/calibration_service.h).
rovdepth_test(app calibration_service_test SOURCES calibration_service_test.cpp DEPS rovdepth_app)

# The server keeps serving, and says so in the status and on the video, while a stage throws.
rovdepth_test(app serving_through_failures_test SOURCES serving_through_failures_test.cpp
  DEPS rovdepth_app opencv_imgcodecs)

# Every program's command line (app/command_line.h), each binary run as a user would. The bench
# is configured after this folder, so the programs are looked up once the whole tree has been
# read; one that this configuration does not build (ROVDEPTH_ONLY) gets an empty path and its
# cases skip.
rovdepth_test(app command_line_test SOURCES command_line_test.cpp DEPS rovdepth_command_line)
function(rovdepth_command_line_test_programs)
  foreach(program rovdepth rovdepth-evaluate rovdepth-match rovdepth-camera-chain rovdepth-bench
          rovdepth-pipeline-bench)
    string(REPLACE "rovdepth-" "" macro "${program}")
    string(REPLACE "rovdepth" "server" macro "${macro}")
    string(REPLACE "-" "_" macro "${macro}")
    string(TOUPPER "ROVDEPTH_${macro}_TOOL" macro)
    if(TARGET ${program})
      target_compile_definitions(app_command_line_test PRIVATE
        ${macro}="$<TARGET_FILE:${program}>")
      add_dependencies(app_command_line_test ${program})
    else()
      target_compile_definitions(app_command_line_test PRIVATE ${macro}="")
    endif()
  endforeach()
endfunction()
cmake_language(DEFER DIRECTORY ${ROVDEPTH_SOURCE_ROOT} CALL rovdepth_command_line_test_programs)

# The live parameters behind the REST routes (issue 8 §2): merge patches, refusals, persistence
# (kill -9 included), presets and history.
rovdepth_test(app control_service_test SOURCES control_service_test.cpp DEPS rovdepth_app)
# Rig::Apply by component, and the status of each change (issue 8).
rovdepth_test(app rig_apply_test SOURCES rig_apply_test.cpp DEPS rovdepth_app)
# The telemetry messages against shared/telemetry.schema.json; PipelineBackend's events.
rovdepth_test(app telemetry_test SOURCES telemetry_test.cpp DEPS rovdepth_app)
# Saved dashboard layouts (issue 10): the store (shape, 64 at most, restarts, a corrupt file) and
# its routes behind the real server.
rovdepth_test(app layouts_test SOURCES layouts_test.cpp
  DEPS rovdepth_app opencv_core opencv_imgcodecs opencv_imgproc Threads::Threads)
