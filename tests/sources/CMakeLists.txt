rovdepth_test(sources synthetic_dive_test
  SOURCES synthetic_dive_test.cpp
  DEPS rovdepth_sources nlohmann_json::nlohmann_json GTest::gmock opencv_calib3d opencv_imgproc)
rovdepth_test(sources simulated_arm_test
  SOURCES simulated_arm_test.cpp
  DEPS rovdepth_sources nlohmann_json::nlohmann_json GTest::gmock opencv_calib3d opencv_imgproc)
# The dive through a rig in the photogrammetric model (issue 11 §1).
rovdepth_test(sources photogrammetric_dive_test
  SOURCES photogrammetric_dive_test.cpp
  DEPS rovdepth_sources nlohmann_json::nlohmann_json opencv_imgproc)
# Not a test: writes PNGs of the shipped dive for people to look at.
add_executable(sources_dive_preview dive_preview.cpp)
target_link_libraries(sources_dive_preview PRIVATE rovdepth_sources nlohmann_json::nlohmann_json
  opencv_imgcodecs opencv_imgproc)
target_include_directories(sources_dive_preview PRIVATE ${ROVDEPTH_SOURCE_ROOT}/tests)
# Wall-clock and CPU-time bounds: labelled "timing", run alone (see rovdepth_test()).
rovdepth_test(sources synthetic_dive_timing_test TIMING
  SOURCES synthetic_dive_timing_test.cpp
  DEPS rovdepth_sources nlohmann_json::nlohmann_json)
rovdepth_test(sources simulated_arm_timing_test TIMING
  SOURCES simulated_arm_timing_test.cpp
  DEPS rovdepth_sources nlohmann_json::nlohmann_json)
# Camera controls while running (issue 8): noise, haze, marine snow, measured from the frames.
rovdepth_test(sources synthetic_controls_test TIMING
  SOURCES synthetic_controls_test.cpp
  DEPS rovdepth_sources nlohmann_json::nlohmann_json)
# CANopen joints (issue 9 §3): decoding tables, counts to angles, the tracker's health; the
# channel over a socketpair (kernel receive times), candump logs, the sources' threads.
rovdepth_test(sources canopen_test LABELS can SOURCES canopen_test.cpp DEPS rovdepth_sources)
rovdepth_test(sources can_channel_test LABELS can SOURCES can_channel_test.cpp DEPS rovdepth_sources)
rovdepth_test(sources can_joint_sources_test LABELS can replay
  SOURCES can_joint_sources_test.cpp DEPS rovdepth_sources)
# GigE cameras through Aravis (issue 9 §2). The options and pairing rule alone, then the source
# against two arv-fake-gv-camera-0.8 in a network namespace of its own (the whole binary is one
# CTest test, since gtest_discover_tests cannot list it from outside the namespace); skipped
# where the fake camera or the namespace cannot be had.
rovdepth_test(sources gige_options_test LABELS gige SOURCES gige_options_test.cpp
  DEPS rovdepth_sources)
add_executable(sources_gige_stereo_test gige_stereo_test.cpp)
target_compile_options(sources_gige_stereo_test PRIVATE ${ROVDEPTH_TEST_COMPILE_OPTIONS})
target_include_directories(sources_gige_stereo_test PRIVATE ${ROVDEPTH_SOURCE_ROOT}/tests)
target_link_libraries(sources_gige_stereo_test PRIVATE rovdepth_sources GTest::gtest
  GTest::gtest_main)
add_test(NAME sources/gige_stereo
  COMMAND ${ROVDEPTH_SOURCE_ROOT}/tests/support/in_gige_namespace.sh
          $<TARGET_FILE:sources_gige_stereo_test>)
set_tests_properties(sources/gige_stereo PROPERTIES LABELS "unit;gige;timing" RUN_SERIAL TRUE
  SKIP_RETURN_CODE 77 TIMEOUT 180)
# Recorded dives, files and V4L2 (issue 9 §4): the writer read back, its stops, the replay clock.
rovdepth_test(sources recording_test LABELS replay
  SOURCES recording_test.cpp
  DEPS rovdepth_sources opencv_imgcodecs opencv_videoio nlohmann_json::nlohmann_json)
# The synthetic calibration target (issue 11 §3): poses, pattern, and detected corners within
# about 0.1 px of the true projections.
rovdepth_test(sources calibration_target_test SOURCES calibration_target_test.cpp
  DEPS rovdepth_sources rovdepth_config opencv_calib3d)
