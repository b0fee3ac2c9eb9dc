pc_add_module(synth SOURCES trajectory.cc DEPS posecompass_geometry posecompass_util)
pc_add_test(synth_test SOURCES trajectory_test.cc DEPS posecompass_synth)
