// A GoogleTest fixture for in-process CLI tests: a temporary folder per test
// (and per process, so ctest -j runs tests side by side), RunCli with stderr
// captured, and the check that bad input gives exactly one error line.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "posecompass/cli/command_registry.h"

namespace posecompass {

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("pc_cli_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // A path inside the test's folder.
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  // Runs `posecompass --log-level warn ARGS...`; returns the exit code and keeps stderr.
  int Run(std::vector<std::string> args) {
    args.insert(args.begin(), {"posecompass", "--log-level", "warn"});
    ::testing::internal::CaptureStderr();
    const int code = RunCli(args);
    stderr_ = ::testing::internal::GetCapturedStderr();
    return code;
  }

  // Expects a failure whose stderr names `expected`, in exactly one line.
  void ExpectError(const std::vector<std::string>& args, const std::string& expected) {
    EXPECT_NE(Run(args), 0) << fmt::format("{}", fmt::join(args, " "));
    EXPECT_NE(stderr_.find(expected), std::string::npos) << stderr_;
    EXPECT_EQ(std::count(stderr_.begin(), stderr_.end(), '\n'), 1) << stderr_;
  }

  std::filesystem::path dir_;
  std::string stderr_;
};

}  // namespace posecompass
