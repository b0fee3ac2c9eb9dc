pc_add_module(geometry
  SOURCES pose.cc camera.cc similarity.cc scene_scale.cc
  DEPS posecompass_util Eigen3::Eigen)
pc_add_test(geometry_test SOURCES pose_test.cc similarity_test.cc scene_scale_test.cc
  DEPS posecompass_geometry posecompass_util)
