pc_add_module(util
  SOURCES numbers.cc files.cc progress.cc
  DEPS fmt::fmt spdlog::spdlog TBB::tbb)
pc_add_test(util_test SOURCES numbers_test.cc files_test.cc DEPS posecompass_util)
