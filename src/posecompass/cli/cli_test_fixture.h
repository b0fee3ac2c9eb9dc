// A GoogleTest fixture for in-process CLI tests: a temporary folder per test
// (and per process, so ctest -j runs tests side by side), RunCli with stderr
// captured, and the check that bad input gives exactly one error line.
#pragma once

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "posecompass/cli/command_registry.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {

class CliTest : public ::testing::Test {
 protected:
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

  TempFolder temp_{"cli"};
  std::filesystem::path dir_ = temp_.path();
  std::string stderr_;
};

}  // namespace posecompass
