# Sources are globbed: several matchers (ELAS, SGBM) and their helpers live side by side here.
file(GLOB STEREO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
rovdepth_module(stereo
  SOURCES ${STEREO_SOURCES}
  DEPS opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d Threads::Threads)
