// Reinhard transfer and histogram matching checked on their defining property.
#include "posecompass/align/colour_transfer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

// A smooth image with noise, values kept inside (lo, hi) so no transfer clips.
Image TestImage(int width, int height, std::uint64_t seed, double lo, double hi) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> noise(-1.0, 1.0);
  Image image(width, height, 3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      for (int c = 0; c < 3; ++c) {
        const double t = 0.5 + 0.3 * std::sin(0.2 * x + 0.13 * y * (c + 1) + c) + 0.1 * noise(rng);
        image.at(x, y, c) = static_cast<float>(lo + (hi - lo) * std::clamp(t, 0.0, 1.0));
      }
    }
  }
  return image;
}

TEST(ColourTransferTest, LabRoundTripsAndKnowsWhite) {
  const Image rgb = TestImage(20, 10, 1, 0.0, 1.0);
  const Image back = LabToSrgb(SrgbToLab(rgb));
  for (size_t k = 0; k < rgb.data.size(); ++k) EXPECT_NEAR(back.data[k], rgb.data[k], 1e-4);
  Image white(1, 1, 3, 1.0f);
  const Image lab = SrgbToLab(white);
  EXPECT_NEAR(lab.data[0], 100.0, 1e-3);
  EXPECT_NEAR(lab.data[1], 0.0, 1e-3);
  EXPECT_NEAR(lab.data[2], 0.0, 1e-3);
}

TEST(ColourTransferTest, ReinhardMatchesTheReferenceLabMeanAndStd) {
  // A dull, dark render against a brighter reference of another size.
  const Image source = TestImage(40, 30, 2, 0.15, 0.55);
  const Image reference = TestImage(64, 48, 3, 0.3, 0.8);
  const Image aligned = ReinhardTransfer(source, reference);
  ASSERT_EQ(aligned.width, 40);
  const ChannelStats want = ComputeChannelStats(SrgbToLab(reference));
  const ChannelStats got = ComputeChannelStats(SrgbToLab(aligned));
  const ChannelStats before = ComputeChannelStats(SrgbToLab(source));
  for (size_t c = 0; c < 3; ++c) {
    EXPECT_NEAR(got.mean[c], want.mean[c], 0.05) << c;
    EXPECT_NEAR(got.stddev[c], want.stddev[c], 0.05) << c;
  }
  EXPECT_GT(std::abs(before.mean[0] - want.mean[0]), 5.0) << "the test needs different images";
}

// Largest gap between the empirical CDFs of one channel (Kolmogorov-Smirnov).
double CdfDistance(const Image& a, const Image& b, int channel) {
  const auto values = [channel](const Image& image) {
    std::vector<float> v;
    for (size_t p = 0; p < image.pixels(); ++p)
      v.push_back(image.data[3 * p + static_cast<size_t>(channel)]);
    std::sort(v.begin(), v.end());
    return v;
  };
  const std::vector<float> va = values(a), vb = values(b);
  double worst = 0.0;
  for (float t = 0.0f; t <= 1.0f; t += 1.0f / 512) {
    const double fa =
        static_cast<double>(std::upper_bound(va.begin(), va.end(), t) - va.begin()) / va.size();
    const double fb =
        static_cast<double>(std::upper_bound(vb.begin(), vb.end(), t) - vb.begin()) / vb.size();
    worst = std::max(worst, std::abs(fa - fb));
  }
  return worst;
}

TEST(ColourTransferTest, HistogramMatchingMakesTheCdfsMatch) {
  const Image source = TestImage(50, 40, 4, 0.0, 0.6);
  Image reference = TestImage(70, 30, 5, 0.2, 1.0);
  for (float& v : reference.data) v = v * v;  // a differently shaped distribution
  const Image matched = MatchHistograms(source, reference);
  for (int c = 0; c < 3; ++c) {
    EXPECT_GT(CdfDistance(source, reference, c), 0.3) << c;
    EXPECT_LT(CdfDistance(matched, reference, c), 0.01) << c;
  }
  // The mapping is monotone: the order of the source values is kept.
  for (size_t k = 3; k < source.data.size(); k += 3) {
    if (source.data[k] > source.data[0]) {
      EXPECT_GE(matched.data[k], matched.data[0]);
    }
  }
}

TEST(ColourTransferTest, RejectsGrayImages) {
  const Image gray(4, 4, 1, 0.5f);
  const Image rgb(4, 4, 3, 0.5f);
  EXPECT_THROW(ReinhardTransfer(gray, rgb), InputError);
  EXPECT_THROW(MatchHistograms(rgb, gray), InputError);
}

}  // namespace
}  // namespace posecompass
