rovdepth_module(geometry
  SOURCES rigid_transform.cpp arm_model.cpp camera_chain.cpp
  DEPS Eigen3::Eigen)
