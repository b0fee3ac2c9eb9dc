#include "posecompass/util/numbers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

TEST(Numbers, FormatDoubleRoundTrips) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> dist(-1e6, 1e6);
  for (int i = 0; i < 10000; ++i) {
    const double value = dist(rng) * std::pow(10.0, static_cast<int>(rng() % 20) - 10);
    double back = 0.0;
    ASSERT_TRUE(ParseDouble(FormatDouble(value), &back));
    EXPECT_EQ(back, value);
  }
  EXPECT_EQ(FormatDouble(0.1), "0.1");
  EXPECT_EQ(FormatDouble(1.0), "1");
}

TEST(Numbers, ParseDoubleIsStrict) {
  double value = 0.0;
  EXPECT_TRUE(ParseDouble(" 1.5\t", &value));
  EXPECT_EQ(value, 1.5);
  EXPECT_TRUE(ParseDouble("+2e3", &value));
  EXPECT_EQ(value, 2000.0);
  EXPECT_FALSE(ParseDouble("", &value));
  EXPECT_FALSE(ParseDouble("1.5x", &value));
  EXPECT_FALSE(ParseDouble("abc", &value));
  EXPECT_FALSE(ParseDouble("1e999", &value));
  EXPECT_THROW(ParseDoubleOrThrow("x", "f.csv:3 column tx"), InputError);
  try {
    ParseDoubleOrThrow("x", "f.csv:3 column tx");
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("f.csv:3 column tx"), std::string::npos);
  }
}

TEST(Numbers, ParseInt) {
  EXPECT_EQ(ParseIntOrThrow("42", "x"), 42);
  EXPECT_THROW(ParseIntOrThrow("-1", "x"), InputError);
  EXPECT_THROW(ParseIntOrThrow("4.2", "x"), InputError);
}

}  // namespace
}  // namespace posecompass
