pc_add_module(procedural SOURCES procedural_scene.cc
  DEPS posecompass_scene posecompass_util Eigen3::Eigen)
