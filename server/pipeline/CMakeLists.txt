rovdepth_module(pipeline
  SOURCES pipeline_options.cpp frame_processor.cpp pipeline.cpp
  DEPS rovdepth_base rovdepth_depth rovdepth_sources rovdepth_stereo rovdepth_camera rovdepth_geometry
       opencv_imgcodecs Threads::Threads)
