rovdepth_module(geometry
  SOURCES rigid_transform.cpp
  DEPS Eigen3::Eigen)
