pc_add_module(eval SOURCES evaluation.cc DEPS posecompass_ranking)
pc_add_test(eval_test SOURCES evaluation_test.cc DEPS posecompass_eval)
