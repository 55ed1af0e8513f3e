rovdepth_module(camera
  SOURCES stereo_rig.cpp rectifier.cpp photogrammetric_model.cpp model_conversion.cpp
  DEPS rovdepth_geometry opencv_core opencv_imgproc opencv_calib3d)
