rovdepth_test(geometry rigid_transform_test
  SOURCES rigid_transform_test.cpp
  DEPS rovdepth_geometry GTest::gmock)
rovdepth_test(geometry arm_model_test
  SOURCES arm_model_test.cpp
  DEPS rovdepth_geometry GTest::gmock)
rovdepth_test(geometry camera_chain_test
  SOURCES camera_chain_test.cpp
  DEPS rovdepth_geometry GTest::gmock)
