pc_add_module(geometry
  SOURCES pose.cc camera.cc
  DEPS posecompass_util Eigen3::Eigen)
pc_add_test(geometry_test SOURCES pose_test.cc DEPS posecompass_geometry)
