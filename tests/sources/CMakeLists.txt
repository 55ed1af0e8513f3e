rovdepth_test(sources synthetic_dive_test
  SOURCES synthetic_dive_test.cpp
  DEPS rovdepth_sources nlohmann_json::nlohmann_json GTest::gmock opencv_calib3d opencv_imgproc)
rovdepth_test(sources simulated_arm_test
  SOURCES simulated_arm_test.cpp
  DEPS rovdepth_sources nlohmann_json::nlohmann_json GTest::gmock opencv_calib3d opencv_imgproc)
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
# Recorded dives, files and V4L2 (issue 9 §4): the writer read back, its stops, the replay clock.
rovdepth_test(sources recording_test LABELS replay
  SOURCES recording_test.cpp
  DEPS rovdepth_sources opencv_imgcodecs opencv_videoio nlohmann_json::nlohmann_json)
