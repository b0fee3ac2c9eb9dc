pc_add_module(util
  SOURCES error.cc numbers.cc files.cc progress.cc statistics.cc temp_folder.cc
  DEPS fmt::fmt spdlog::spdlog TBB::tbb)
pc_add_test(util_test
  SOURCES error_test.cc numbers_test.cc files_test.cc statistics_test.cc
  DEPS posecompass_util)
