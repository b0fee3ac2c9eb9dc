pc_add_module(observability SOURCES observability.cc
  DEPS posecompass_render posecompass_image posecompass_geometry posecompass_util TBB::tbb)
pc_add_test(observability_test SOURCES observability_test.cc
  DEPS posecompass_observability posecompass_synth posecompass_util)
