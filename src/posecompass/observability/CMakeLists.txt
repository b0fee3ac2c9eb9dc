pc_add_module(observability SOURCES observability.cc
  DEPS posecompass_render posecompass_image TBB::tbb)
pc_add_test(observability_test SOURCES observability_test.cc
  DEPS posecompass_observability posecompass_synth posecompass_util)
