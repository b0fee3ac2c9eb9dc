#include "posecompass/util/error.h"

#include <gtest/gtest.h>

#include <string>

namespace posecompass {
namespace {

TEST(CheckInput, ThrowsTheFormattedMessage) {
  try {
    PC_CHECK_INPUT(1 + 1 == 3, "{}: expected {}", "file.csv:3", 3);
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "file.csv:3: expected 3");
  }
  EXPECT_NO_THROW(PC_CHECK_INPUT(true, "never"));
}

TEST(AssertDeathTest, ExitsWithStatus3NamingFileAndLine) {
  EXPECT_EXIT(PC_ASSERT(1 + 1 == 3, "{} predictions for {} poses", 2, 4),
              ::testing::ExitedWithCode(kInternalErrorExitStatus),
              "internal error: 2 predictions for 4 poses "
              "\\(posecompass/util/error_test\\.cc:[0-9]+\\)");
  EXPECT_EXIT(PC_ASSERT(false, "plain"), ::testing::ExitedWithCode(3), "internal error: plain");
  PC_ASSERT(true, "never");
}

}  // namespace
}  // namespace posecompass
