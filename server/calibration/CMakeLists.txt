# Calibration from views of a planar target (issue 11): Zhang through OpenCV, Rahman–Krouglicof
# on Ceres. Uses config only to write the rig in the config's shape.
rovdepth_module(calibration
  SOURCES board.cpp bundle.cpp calibration.cpp rahman_krouglicof.cpp zhang.cpp
  DEPS rovdepth_camera rovdepth_config Ceres::ceres opencv_calib3d opencv_imgproc
       nlohmann_json::nlohmann_json)
