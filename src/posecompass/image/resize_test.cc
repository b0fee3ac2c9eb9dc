#include "posecompass/image/resize.h"

#include <gtest/gtest.h>

#include <random>

#include "posecompass/image/image_test_util.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

double Mean(const Image& image, int channel) {
  double sum = 0.0;
  for (size_t i = channel; i < image.data.size(); i += image.channels) sum += image.data[i];
  return sum / image.pixels();
}

TEST(ResizeAreaTest, IntegerFactorIsBlockMean) {
  const Image image = RandomImage(8, 6, 3, 1);
  const Image small = ResizeArea(image, 4, 3);
  ASSERT_EQ(small.width, 4);
  ASSERT_EQ(small.height, 3);
  ASSERT_EQ(small.channels, 3);
  for (int y = 0; y < 3; ++y) {
    for (int x = 0; x < 4; ++x) {
      for (int c = 0; c < 3; ++c) {
        const double mean = (double(image.at(2 * x, 2 * y, c)) + image.at(2 * x + 1, 2 * y, c) +
                             image.at(2 * x, 2 * y + 1, c) + image.at(2 * x + 1, 2 * y + 1, c)) /
                            4.0;
        EXPECT_NEAR(small.at(x, y, c), mean, 1e-6);
      }
    }
  }
}

TEST(ResizeAreaTest, FractionalFactorByHand) {
  // 3 -> 2: footprints [0, 1.5) and [1.5, 3).
  Image row(3, 1, 1);
  row.data = {0.0f, 0.3f, 0.9f};
  const Image out = ResizeArea(row, 2, 1);
  EXPECT_NEAR(out.at(0, 0), (0.0 + 0.5 * 0.3) / 1.5, 1e-7);
  EXPECT_NEAR(out.at(1, 0), (0.5 * 0.3 + 0.9) / 1.5, 1e-7);
}

TEST(ResizeAreaTest, KeepsTheMeanAndConstants) {
  const Image image = RandomImage(64, 48, 1, 2);
  const Image small = ResizeArea(image, 16, 12);
  EXPECT_NEAR(Mean(small, 0), Mean(image, 0), 1e-6);
  const Image odd = ResizeArea(image, 13, 7);
  EXPECT_NEAR(Mean(odd, 0), Mean(image, 0), 1e-6);
  const Image constant = ResizeArea(Image(17, 9, 2, 0.25f), 5, 4);
  for (float v : constant.data) EXPECT_NEAR(v, 0.25f, 1e-7);
  const Image same = ResizeArea(image, 64, 48);
  EXPECT_EQ(same.data, image.data);
}

TEST(ResizeBilinearTest, SamplesBetweenPixelCentres) {
  // 2 -> 4: outputs sample at u = -0.25 (clamped to 0), 0.25, 0.75, 1.25 (-> 1).
  Image row(2, 1, 1);
  row.data = {0.0f, 1.0f};
  const Image out = ResizeBilinear(row, 4, 1);
  EXPECT_FLOAT_EQ(out.at(0, 0), 0.0f);
  EXPECT_FLOAT_EQ(out.at(1, 0), 0.25f);
  EXPECT_FLOAT_EQ(out.at(2, 0), 0.75f);
  EXPECT_FLOAT_EQ(out.at(3, 0), 1.0f);
  // 4 -> 2 samples at u = 0.5 and 2.5: midpoints.
  Image four(4, 1, 1);
  four.data = {0.0f, 0.2f, 0.4f, 1.0f};
  const Image half = ResizeBilinear(four, 2, 1);
  EXPECT_FLOAT_EQ(half.at(0, 0), 0.1f);
  EXPECT_FLOAT_EQ(half.at(1, 0), 0.7f);
}

TEST(ResizeBilinearTest, ReproducesLinearRampsAndIdentity) {
  Image ramp(10, 8, 1);
  for (int y = 0; y < 8; ++y) {
    for (int x = 0; x < 10; ++x) ramp.at(x, y) = 0.05f * x + 0.02f * y;
  }
  const Image big = ResizeBilinear(ramp, 20, 16);
  // Away from the clamped border, a linear function is reproduced exactly.
  for (int y = 1; y < 15; ++y) {
    for (int x = 1; x < 19; ++x) {
      const double u = (x + 0.5) * 0.5 - 0.5;
      const double v = (y + 0.5) * 0.5 - 0.5;
      EXPECT_NEAR(big.at(x, y), 0.05 * u + 0.02 * v, 1e-6);
    }
  }
  const Image image = RandomImage(9, 7, 4, 3);
  EXPECT_EQ(ResizeBilinear(image, 9, 7).data, image.data);
}

TEST(ResizeTest, RejectsBadSizes) {
  EXPECT_THROW(ResizeArea(Image(4, 4, 1), 0, 2), InputError);
  EXPECT_THROW(ResizeBilinear(Image(), 2, 2), InputError);
}

}  // namespace
}  // namespace posecompass
