rovdepth_module(depth
  SOURCES depth_options.cpp colormap.cpp distance_map.cpp overlay.cpp nearest_surface.cpp
  DEPS rovdepth_camera rovdepth_geometry rovdepth_stereo opencv_core opencv_imgproc)
