#include "posecompass/image/image_maps.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <utility>

#include "posecompass/image/image_test_util.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

// Random image with only a few grey levels, so windows have repeated bins.
Image RandomLevels(int width, int height, int levels, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> level(0, levels - 1);
  Image image(width, height, 1);
  for (float& v : image.data) v = static_cast<float>(level(rng) * 17) / 255.0f;
  return image;
}

// The bin counts of the 9x9 window at (x, y), replicated borders.
std::array<int, kEntropyBins> WindowHistogram(const Image& gray, int x, int y) {
  std::array<int, kEntropyBins> counts{};
  for (int dy = -kEntropyRadius; dy <= kEntropyRadius; ++dy) {
    for (int dx = -kEntropyRadius; dx <= kEntropyRadius; ++dx) {
      const int sx = std::clamp(x + dx, 0, gray.width - 1);
      const int sy = std::clamp(y + dy, 0, gray.height - 1);
      ++counts[EntropyBin(gray.at(sx, sy))];
    }
  }
  return counts;
}

// -sum p log2 p over the 9x9 window, replicated borders, in plain double.
double TextbookEntropy(const Image& gray, int x, int y) {
  double h = 0.0;
  for (int n : WindowHistogram(gray, x, y)) {
    if (n == 0) continue;
    const double p = n / 81.0;
    h -= p * std::log2(p);
  }
  return h;
}

TEST(LuminanceTest, WeightsAndClamping) {
  Image color(4, 1, 3);
  color.data = {1, 0, 0, 0, 1, 0, 0.5f, 0.5f, 0.5f, 2.0f, 2.0f, -1.0f};
  const Image y = Luminance(color);
  ASSERT_EQ(y.channels, 1);
  EXPECT_FLOAT_EQ(y.at(0, 0), 0.299f);
  EXPECT_FLOAT_EQ(y.at(1, 0), 0.587f);
  EXPECT_FLOAT_EQ(y.at(2, 0), 0.5f);
  EXPECT_EQ(y.at(3, 0), 1.0f);  // 0.299*2 + 0.587*2 - 0.114 > 1

  Image rgba(1, 1, 4);
  rgba.data = {0.0f, 0.0f, 1.0f, 0.0f};
  EXPECT_FLOAT_EQ(Luminance(rgba).at(0, 0), 0.114f);
  Image gray(2, 1, 1);
  gray.data = {-0.25f, std::nanf("")};
  EXPECT_EQ(Luminance(gray).at(0, 0), 0.0f);
  EXPECT_EQ(Luminance(gray).at(1, 0), 0.0f);
  EXPECT_THROW(Luminance(Image(2, 2, 2)), InputError);
}

TEST(SobelTest, HorizontalRampGivesEightK) {
  const float k = 0.125f;
  Image ramp(7, 5, 1);
  for (int y = 0; y < 5; ++y) {
    for (int x = 0; x < 7; ++x) ramp.at(x, y) = k * x;
  }
  const Image g = SobelMagnitude(ramp);
  for (int y = 0; y < 5; ++y) {
    // Replicated borders: the left and right columns see a one-pixel step: 4k.
    EXPECT_EQ(g.at(0, y), 4 * k);
    for (int x = 1; x < 6; ++x) EXPECT_EQ(g.at(x, y), 8 * k) << x << "," << y;
    EXPECT_EQ(g.at(6, y), 4 * k);
  }
}

TEST(SobelTest, VerticalRampAndDiagonalByHand) {
  Image ramp(4, 6, 1);
  for (int y = 0; y < 6; ++y) {
    for (int x = 0; x < 4; ++x) ramp.at(x, y) = 0.5f * y;
  }
  const Image g = SobelMagnitude(ramp);
  EXPECT_EQ(g.at(2, 0), 2.0f);  // 4 * 0.5 at the top row
  EXPECT_EQ(g.at(2, 3), 4.0f);  // 8 * 0.5 inside
  EXPECT_EQ(g.at(0, 5), 2.0f);

  // A single bright pixel at (1, 1) in a 3x3 image of zeros: at (0, 0) the
  // replicated neighbourhood is [0 0 0; 0 0 0; 0 0 1] -> gx = 1, gy = 1.
  Image dot(3, 3, 1, 0.0f);
  dot.at(1, 1) = 1.0f;
  const Image d = SobelMagnitude(dot);
  EXPECT_FLOAT_EQ(d.at(0, 0), std::sqrt(2.0f));
  EXPECT_EQ(d.at(1, 1), 0.0f);        // symmetric around the dot
  EXPECT_FLOAT_EQ(d.at(1, 0), 2.0f);  // gy = 2 (dot below, weight 2)
  EXPECT_FLOAT_EQ(d.at(0, 1), 2.0f);  // gx = 2
}

TEST(SobelTest, ConstantImageHasNoGradient) {
  const Image g = SobelMagnitude(Image(5, 4, 1, 0.7f));
  for (float v : g.data) EXPECT_EQ(v, 0.0f);
  const Image n = NormalizedGradient(Image(5, 4, 1, 0.7f));
  for (float v : n.data) EXPECT_EQ(v, 0.0f);  // 0 / (0 + 1e-8)
}

TEST(SobelTest, NormalizedGradientHasMeanOne) {
  const Image image = RandomGrayImage(33, 21, 2);
  const Image n = NormalizedGradient(image);
  double sum = 0.0;
  for (float v : n.data) sum += v;
  EXPECT_NEAR(sum / n.data.size(), 1.0, 1e-6);
  const Image g = SobelMagnitude(image);
  EXPECT_FLOAT_EQ(n.at(4, 7) / n.at(10, 3), g.at(4, 7) / g.at(10, 3));
}

TEST(EntropyTest, BinsRoundAndClamp) {
  EXPECT_EQ(EntropyBin(0.0f), 0);
  EXPECT_EQ(EntropyBin(-1.0f), 0);
  EXPECT_EQ(EntropyBin(std::nanf("")), 0);
  EXPECT_EQ(EntropyBin(1.0f), 255);
  EXPECT_EQ(EntropyBin(3.0f), 255);
  EXPECT_EQ(EntropyBin(0.5f), 128);  // 127.5 rounds up
  EXPECT_EQ(EntropyBin(10.4f / 255.0f), 10);
  EXPECT_EQ(EntropyBin(10.6f / 255.0f), 11);
}

TEST(EntropyTest, ConstantWindowsHaveZeroEntropy) {
  const Image h = LocalEntropy(Image(12, 10, 1, 0.42f));
  for (float v : h.data) EXPECT_EQ(v, 0.0f);
}

TEST(EntropyTest, TwoLevelWindowsByHand) {
  // Left 40 % dark, right bright: a window centred on the boundary column sees
  // 4 dark and 5 bright columns of 9 rows: 36 / 45 of 81.
  Image image(20, 12, 1, 0.9f);
  for (int y = 0; y < 12; ++y) {
    for (int x = 0; x < 8; ++x) image.at(x, y) = 0.1f;
  }
  const Image h = LocalEntropy(image);
  const auto binary = [](double n, double total) {
    const double p = n / total;
    return -p * std::log2(p) - (1 - p) * std::log2(1 - p);
  };
  // The map holds floats: compare to float precision.
  EXPECT_NEAR(h.at(8, 6), binary(36, 81), 1e-6);  // columns 4..7 dark
  EXPECT_NEAR(h.at(7, 6), binary(45, 81), 1e-6);  // columns 3..7 dark
  EXPECT_EQ(h.at(2, 6), 0.0f);                    // all dark
  EXPECT_EQ(h.at(17, 0), 0.0f);                   // all bright (borders replicated)
  // A 40/41 split of one window by hand: -(40/81) log2(40/81) - (41/81) log2(41/81).
  std::array<int, kEntropyBins> counts{};
  counts[3] = 40;
  counts[200] = 41;
  EXPECT_NEAR(HistogramEntropyBits(counts), 0.9998900524545518, 1e-11);
  counts[3] = 81;
  counts[200] = 0;
  EXPECT_EQ(HistogramEntropyBits(counts), 0.0);
  // 81 distinct values: log2(81).
  std::array<int, kEntropyBins> flat{};
  for (int i = 0; i < 81; ++i) flat[i * 3] = 1;
  EXPECT_NEAR(HistogramEntropyBits(flat), std::log2(81.0), 1e-11);
}

TEST(EntropyTest, ReplicatedBordersByHand) {
  // Only the corner pixel differs; the window at (0, 0) replicates it into a
  // 5x5 block (rows and columns -4..0 all read it): 25 of 81 samples.
  Image image(10, 10, 1, 0.0f);
  image.at(0, 0) = 1.0f;
  const Image h = LocalEntropy(image);
  const double p = 25.0 / 81.0;
  EXPECT_NEAR(h.at(0, 0), -p * std::log2(p) - (1 - p) * std::log2(1 - p), 1e-6);
  const double q = 1.0 / 81.0;  // at (4, 4) the corner is seen once
  EXPECT_NEAR(h.at(4, 4), -q * std::log2(q) - (1 - q) * std::log2(1 - q), 1e-6);
  EXPECT_EQ(h.at(5, 5), 0.0f);
}

TEST(EntropyTest, SlidingHistogramEqualsBruteForceExactly) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const Image image = seed == 1 ? RandomGrayImage(37, 23, seed) : RandomLevels(29, 31, 5, seed);
    const Image h = LocalEntropy(image);
    for (int y = 0; y < image.height; ++y) {
      for (int x = 0; x < image.width; ++x) {
        const std::array<int, kEntropyBins> counts = WindowHistogram(image, x, y);
        ASSERT_EQ(h.at(x, y), static_cast<float>(HistogramEntropyBits(counts)))
            << seed << " at " << x << "," << y;
        ASSERT_NEAR(h.at(x, y), TextbookEntropy(image, x, y), 1e-6);
      }
    }
  }
}

TEST(EntropyTest, FixedPointEntropyIsCloseToTextbook) {
  std::mt19937 rng(4);
  std::uniform_int_distribution<int> bin(0, 30);
  for (int trial = 0; trial < 200; ++trial) {
    std::array<int, kEntropyBins> counts{};
    const int total = 1 + trial * 20;
    for (int i = 0; i < total; ++i) ++counts[bin(rng)];
    double textbook = 0.0;
    for (int n : counts) {
      if (n > 0) textbook -= n / double(total) * std::log2(n / double(total));
    }
    ASSERT_NEAR(HistogramEntropyBits(counts), textbook, 1e-11) << total;
  }
  std::array<int, kEntropyBins> none{};
  EXPECT_THROW(HistogramEntropyBits(none), InputError);
}

TEST(RatioTest, ValuesByHand) {
  EXPECT_FLOAT_EQ(StereoRatio(0.75f, 0.25f), 0.5f);
  EXPECT_EQ(StereoRatio(0.4f, 0.4f), 0.0f);
  EXPECT_EQ(StereoRatio(0.0f, 0.0f), 0.0f);  // 0 / 1e-8
  EXPECT_FLOAT_EQ(StereoRatio(0.5f, 0.0f), 1.0f);
  EXPECT_FLOAT_EQ(StereoRatio(1e-8f, 0.0f), 0.5f);  // the 1e-8 matters near black
  Image plus(2, 1, 1);
  plus.data = {0.75f, 0.2f};
  Image minus(2, 1, 1);
  minus.data = {0.25f, 0.2f};
  const Image r = StereoRatio(plus, minus);
  EXPECT_FLOAT_EQ(r.at(0, 0), 0.5f);
  EXPECT_EQ(r.at(1, 0), 0.0f);
  EXPECT_THROW(StereoRatio(plus, Image(3, 1, 1)), InputError);
}

TEST(GateTest, SigmoidValues) {
  EXPECT_EQ(Gate(0.0), 0.5);
  EXPECT_NEAR(Gate(0.1), 1.0 / (1.0 + std::exp(-1.0)), 1e-15);
  EXPECT_NEAR(Gate(0.1), 0.7310585786300049, 1e-15);
  EXPECT_NEAR(Gate(-0.1), 0.2689414213699951, 1e-15);
  EXPECT_NEAR(Gate(0.5), 0.9933071490757153, 1e-15);
  EXPECT_NEAR(Gate(1.0) + Gate(-1.0), 1.0, 1e-15);
  EXPECT_NEAR(ObservabilityWeight(0.5, 0.2, 3.0), 0.125, 1e-15);
  EXPECT_NEAR(ObservabilityWeight(1.0, 1.0, 8.0), Gate(0.5) * Gate(0.8) * Gate(5.0), 1e-15);
  EXPECT_LT(ObservabilityWeight(0.0, 0.0, 0.0), 1e-15);  // transparent, black, flat
  GateThresholds gates;
  gates.opacity = 0.9;
  gates.luminance = 0.0;
  gates.entropy_bits = 1.0;
  EXPECT_NEAR(ObservabilityWeight(0.9, 0.0, 1.0, gates), 0.125, 1e-15);
  EXPECT_NEAR(ObservabilityWeight(1.0, 0.1, 2.0, gates), Gate(0.1) * Gate(0.1) * Gate(1.0), 1e-15);
}

TEST(ObservabilityMapsTest, FusedPassEqualsComposedMaps) {
  const int w = 41;
  const int h = 27;
  const Image center = RandomLevels(w, h, 40, 5);
  Image plus = RandomGrayImage(w, h, 6);
  Image minus = RandomGrayImage(w, h, 7);
  plus.at(3, 3) = 0.0f;
  minus.at(3, 3) = 0.0f;
  const Image opacity = RandomGrayImage(w, h, 8);

  const ObservabilityMaps maps = ComputeObservabilityMaps(center, plus, minus, opacity);
  const Image gradient = NormalizedGradient(center);
  const Image ratio = StereoRatio(plus, minus);
  const Image entropy = LocalEntropy(center);
  const Image weight = ObservabilityWeight(opacity, center, entropy);
  EXPECT_EQ(maps.gradient.data, gradient.data);
  EXPECT_EQ(maps.ratio.data, ratio.data);
  EXPECT_EQ(maps.entropy.data, entropy.data);
  EXPECT_EQ(maps.weight.data, weight.data);
  double sum = 0.0;
  for (size_t i = 0; i < center.data.size(); ++i) {
    sum += static_cast<double>(weight.data[i]) * gradient.data[i] * ratio.data[i];
  }
  EXPECT_EQ(maps.weighted_mean, sum / center.data.size());
  EXPECT_GT(maps.weighted_mean, 0.0);

  const ObservabilityMaps lean =
      ComputeObservabilityMaps(center, plus, minus, opacity, /*keep_maps=*/false);
  EXPECT_EQ(lean.weighted_mean, maps.weighted_mean);
  GateThresholds gates;
  gates.entropy_bits = 1.5;
  const ObservabilityMaps shifted =
      ComputeObservabilityMaps(center, plus, minus, opacity, true, gates);
  EXPECT_EQ(shifted.weight.data, ObservabilityWeight(opacity, center, entropy, gates).data);
  EXPECT_GT(shifted.weighted_mean, maps.weighted_mean);  // a lower entropy gate passes more
  EXPECT_TRUE(lean.gradient.empty());
  EXPECT_TRUE(lean.weight.empty());
}

// The means are those of the composed maps, pixel by pixel (to rounding: the
// compiler may fuse the sums' multiply-adds); asking for them leaves
// weighted_mean's bits as they are.
TEST(ObservabilityMapsTest, MeansOfEveryFactorEqualTheComposedMaps) {
  const int w = 23;
  const int h = 17;
  const Image center = RandomLevels(w, h, 30, 11);
  Image plus = RandomGrayImage(w, h, 12);
  Image minus = RandomGrayImage(w, h, 13);
  plus.at(2, 5) = minus.at(2, 5) = 0.25f;  // r = 0 here: the lean pass skips the pixel
  const Image opacity = RandomGrayImage(w, h, 14);
  const Image gradient = NormalizedGradient(center);
  const Image magnitude = SobelMagnitude(center);
  const Image ratio = StereoRatio(plus, minus);
  const Image entropy = LocalEntropy(center);
  ObservabilityMeans expected;
  for (size_t i = 0; i < center.data.size(); ++i) {
    const GateValues gate = ObservabilityGates(opacity.data[i], center.data[i], entropy.data[i]);
    const float weight = static_cast<float>(gate.Weight());
    EXPECT_EQ(
        weight,
        static_cast<float>(ObservabilityWeight(opacity.data[i], center.data[i], entropy.data[i])));
    expected.opacity_gate += gate.opacity;
    expected.luminance_gate += gate.luminance;
    expected.entropy_gate += gate.entropy;
    expected.weight += weight;
    expected.gradient += gradient.data[i];
    expected.ratio += ratio.data[i];
    expected.gradient_ratio += static_cast<double>(gradient.data[i]) * ratio.data[i];
    expected.raw_gradient += magnitude.data[i];
    expected.opacity += opacity.data[i];
    expected.luminance += center.data[i];
    expected.entropy_bits += entropy.data[i];
  }
  const double n = static_cast<double>(center.data.size());
  ObservabilityMeans means;
  const ObservabilityMaps lean = ComputeObservabilityMaps(center, plus, minus, opacity, false);
  const ObservabilityMaps with =
      ComputeObservabilityMaps(center, plus, minus, opacity, false, {}, &means);
  EXPECT_EQ(with.weighted_mean, lean.weighted_mean);
  EXPECT_EQ(means.weighted, lean.weighted_mean);
  EXPECT_TRUE(with.weight.empty());  // the means keep no maps
  // Each mean (all but `weighted`, checked above) to 1e-12 of its size, plus 1e-12.
  for (const auto& [name, field] : {std::pair{"opacity_gate", &ObservabilityMeans::opacity_gate},
                                    {"luminance_gate", &ObservabilityMeans::luminance_gate},
                                    {"entropy_gate", &ObservabilityMeans::entropy_gate},
                                    {"weight", &ObservabilityMeans::weight},
                                    {"gradient", &ObservabilityMeans::gradient},
                                    {"ratio", &ObservabilityMeans::ratio},
                                    {"gradient_ratio", &ObservabilityMeans::gradient_ratio},
                                    {"raw_gradient", &ObservabilityMeans::raw_gradient},
                                    {"opacity", &ObservabilityMeans::opacity},
                                    {"luminance", &ObservabilityMeans::luminance},
                                    {"entropy_bits", &ObservabilityMeans::entropy_bits}}) {
    EXPECT_NEAR(means.*field, expected.*field / n, 1e-12 * (1.0 + std::abs(means.*field))) << name;
  }
  EXPECT_NEAR(means.gradient, 1.0, 1e-6);  // g_hat has mean 1
}

// A flat grey view fully opaque, with offset views by hand: every mean is known.
TEST(ObservabilityMapsTest, MeansOfAFlatViewByHand) {
  const Image center(16, 12, 1, 0.5f);
  const Image plus(16, 12, 1, 0.6f);
  const Image minus(16, 12, 1, 0.2f);
  const Image opacity(16, 12, 1, 1.0f);
  ObservabilityMeans means;
  const ObservabilityMaps maps =
      ComputeObservabilityMaps(center, plus, minus, opacity, false, {}, &means);
  EXPECT_EQ(maps.weighted_mean, 0.0);  // no gradient
  EXPECT_EQ(means.gradient, 0.0);
  EXPECT_EQ(means.raw_gradient, 0.0);
  EXPECT_NEAR(means.ratio, 0.4 / 0.8, 1e-6);
  EXPECT_NEAR(means.opacity_gate, Gate(0.5), 1e-12);
  EXPECT_NEAR(means.luminance_gate, Gate(0.3), 1e-12);
  EXPECT_NEAR(means.entropy_gate, Gate(-3.0), 1e-15);  // one grey level: 0 bits
  EXPECT_NEAR(means.weight, Gate(0.5) * Gate(0.3) * Gate(-3.0), 1e-9);
  EXPECT_EQ(means.entropy_bits, 0.0);
  EXPECT_NEAR(means.luminance, 0.5, 1e-12);
  EXPECT_NEAR(means.opacity, 1.0, 1e-12);
}

TEST(ObservabilityMapsTest, IdenticalOffsetViewsScoreZero) {
  const Image center = RandomGrayImage(20, 15, 9);
  const Image side = RandomGrayImage(20, 15, 10);
  const Image opacity(20, 15, 1, 1.0f);
  EXPECT_EQ(ComputeObservabilityMaps(center, side, side, opacity, false).weighted_mean, 0.0);
  EXPECT_THROW(ComputeObservabilityMaps(center, side, Image(20, 14, 1), opacity), InputError);
}

}  // namespace
}  // namespace posecompass
