# Camera suite: the camera models and their conversions, rectification (issue 11 §1).
rovdepth_test(camera model_conversion SOURCES model_conversion_test.cpp DEPS rovdepth_camera)
rovdepth_test(camera rectifier SOURCES rectifier_test.cpp DEPS rovdepth_camera)
