#include "posecompass/util/statistics.h"

#include <gtest/gtest.h>

#include <cmath>

namespace posecompass {
namespace {

TEST(Median, OddAndEven) {
  EXPECT_EQ(Median({3, 1, 2}), 2.0);
  EXPECT_EQ(Median({4, 1, 3, 2}), 2.5);
  EXPECT_EQ(Median({5}), 5.0);
  EXPECT_EQ(Median({2, 2, 1, 9, 2, 7}), 2.0);
  EXPECT_TRUE(std::isnan(Median({})));
}

}  // namespace
}  // namespace posecompass
