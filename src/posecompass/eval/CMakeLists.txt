pc_add_module(eval SOURCES evaluation.cc coverage.cc
  DEPS posecompass_io posecompass_geometry posecompass_util nlohmann_json::nlohmann_json)
pc_add_test(eval_test SOURCES evaluation_test.cc coverage_test.cc
  DEPS posecompass_eval posecompass_io posecompass_util)
