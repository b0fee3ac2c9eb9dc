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

TEST(SpearmanCorrelationTest, RanksTiesAndDegenerateInput) {
  EXPECT_DOUBLE_EQ(SpearmanCorrelation({1, 2, 3, 4}, {10, 20, 30, 40}), 1.0);
  EXPECT_DOUBLE_EQ(SpearmanCorrelation({1, 2, 3, 4}, {4, 1, 0, -5}), -1.0);
  // Monotone but not linear: still 1.
  EXPECT_DOUBLE_EQ(SpearmanCorrelation({1, 2, 3, 4, 5}, {1, 4, 9, 100, 1000}), 1.0);
  // Ties at their mean rank: ranks (1, 2.5, 2.5, 4) against (1, 2, 3, 4).
  EXPECT_NEAR(SpearmanCorrelation({1, 2, 2, 3}, {1, 2, 3, 4}), 4.5 / std::sqrt(4.5 * 5.0), 1e-12);
  EXPECT_TRUE(std::isnan(SpearmanCorrelation({1, 1, 1}, {1, 2, 3})));
  EXPECT_TRUE(std::isnan(SpearmanCorrelation({1}, {1})));
  EXPECT_TRUE(std::isnan(SpearmanCorrelation({1, 2}, {1, 2, 3})));
}

}  // namespace
}  // namespace posecompass
