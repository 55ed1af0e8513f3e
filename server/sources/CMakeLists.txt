file(GLOB SOURCES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
rovdepth_module(sources
  SOURCES ${SOURCES_SOURCES}
  DEPS rovdepth_base rovdepth_camera rovdepth_geometry opencv_core opencv_imgproc opencv_imgcodecs
    opencv_videoio nlohmann_json::nlohmann_json Threads::Threads PkgConfig::ARAVIS)
