pc_add_module(candidates SOURCES candidates.cc DEPS posecompass_io posecompass_geometry posecompass_util TBB::tbb)
pc_add_test(candidates_test SOURCES candidates_test.cc DEPS posecompass_candidates posecompass_util)
