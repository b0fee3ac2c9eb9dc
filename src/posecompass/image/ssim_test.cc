#include "posecompass/image/ssim.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <string>

#include "posecompass/image/image_test_util.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"

namespace posecompass {
namespace {

Image FromJson(const nlohmann::json& values, int width, int height) {
  Image image(width, height, 1);
  EXPECT_EQ(values.size(), image.data.size());
  for (size_t i = 0; i < image.data.size(); ++i) {
    image.data[i] = static_cast<float>(values[i].get<double>());
  }
  return image;
}

// Plain per-pixel SSIM: a 2D weighted window at every interior pixel, the
// definition written out with no separability and no shared passes.
double ReferenceSsim(const Image& a, const Image& b) {
  const std::vector<double> g = SsimGaussianWeights();
  const int r = SsimConstants::kRadius;
  double sum = 0.0;
  int count = 0;
  for (int y = r; y < a.height - r; ++y) {
    for (int x = r; x < a.width - r; ++x) {
      double ua = 0, ub = 0, uaa = 0, ubb = 0, uab = 0;
      for (int dy = -r; dy <= r; ++dy) {
        for (int dx = -r; dx <= r; ++dx) {
          const double w = g[dy + r] * g[dx + r];
          const double va = a.at(x + dx, y + dy);
          const double vb = b.at(x + dx, y + dy);
          ua += w * va;
          ub += w * vb;
          uaa += w * va * va;
          ubb += w * vb * vb;
          uab += w * va * vb;
        }
      }
      const double c1 = SsimConstants::kC1;
      const double c2 = SsimConstants::kC2;
      sum += (2 * ua * ub + c1) * (2 * (uab - ua * ub) + c2) /
             ((ua * ua + ub * ub + c1) * (uaa - ua * ua + ubb - ub * ub + c2));
      ++count;
    }
  }
  return sum / count;
}

TEST(SsimTest, GaussianWeightsMatchScipy) {
  const std::vector<double> g = SsimGaussianWeights();
  ASSERT_EQ(g.size(), 11u);
  double sum = 0.0;
  for (double v : g) sum += v;
  EXPECT_NEAR(sum, 1.0, 1e-15);
  // scipy.ndimage._gaussian_kernel1d(1.5, 0, 5), printed with numpy.
  EXPECT_NEAR(g[5], 0.26601172486179436, 1e-15);
  EXPECT_NEAR(g[0], 0.00102838008447911, 1e-15);
  EXPECT_EQ(g[0], g[10]);
  EXPECT_EQ(g[3], g[7]);
}

TEST(SsimTest, IdenticalImagesGiveOne) {
  const Image image = RandomGrayImage(40, 30, 1);
  EXPECT_NEAR(Ssim(image, image), 1.0, 1e-12);
  const Image map = SsimMap(image, image);
  for (float v : map.data) ASSERT_NEAR(v, 1.0f, 1e-6f);
}

TEST(SsimTest, ConstantImagesFollowTheClosedForm) {
  // Zero variances: SSIM = (2 mu1 mu2 + C1) / (mu1^2 + mu2^2 + C1) everywhere.
  for (const auto& [mu1, mu2] :
       {std::pair{0.2f, 0.5f}, {0.9f, 0.1f}, {0.0f, 0.01f}, {0.3f, 0.3f}}) {
    const Image a(17, 12, 1, mu1);
    const Image b(17, 12, 1, mu2);
    const double c1 = SsimConstants::kC1;
    const double m1 = mu1;
    const double m2 = mu2;
    const double expected = (2 * m1 * m2 + c1) / (m1 * m1 + m2 * m2 + c1);
    EXPECT_NEAR(Ssim(a, b), expected, 1e-12) << mu1 << " " << mu2;
  }
}

TEST(SsimTest, IsSymmetric) {
  const Image a = RandomGrayImage(23, 19, 2);
  const Image b = RandomGrayImage(23, 19, 3);
  EXPECT_NEAR(Ssim(a, b), Ssim(b, a), 1e-15);
}

TEST(SsimTest, MatchesThePlainPerPixelDefinition) {
  const Image a = RandomGrayImage(37, 29, 4);
  Image b = a;
  std::mt19937 rng(9);
  std::normal_distribution<float> noise(0.0f, 0.1f);
  for (float& v : b.data) v += noise(rng);
  EXPECT_NEAR(Ssim(a, b), ReferenceSsim(a, b), 1e-13);
  const Image c = RandomGrayImage(37, 29, 5);
  EXPECT_NEAR(Ssim(a, c), ReferenceSsim(a, c), 1e-13);
}

TEST(SsimTest, MatchesScikitImageFixtures) {
  const nlohmann::json fixture = nlohmann::json::parse(ReadTextFile(kTestData / "ssim_cases.json"));
  ASSERT_GE(fixture["cases"].size(), 5u);
  int maps_checked = 0;
  for (const nlohmann::json& c : fixture["cases"]) {
    SCOPED_TRACE(c["name"].get<std::string>());
    const int width = c["width"];
    const int height = c["height"];
    const Image a = FromJson(c["a"], width, height);
    const Image b = FromJson(c["b"], width, height);
    const double expected = c["ssim"];
    EXPECT_NEAR(Ssim(a, b), expected, 1e-12);
    EXPECT_NEAR(SsimAgainst(a, {&b, &a})[0], expected, 1e-12);
    if (c.contains("map")) {
      const Image map = SsimMap(a, b);
      const nlohmann::json& golden = c["map"];
      ASSERT_EQ(golden.size(), map.data.size());
      for (size_t i = 0; i < map.data.size(); ++i) {
        ASSERT_NEAR(map.data[i], golden[i].get<double>(), 1e-6) << "pixel " << i;
      }
      ++maps_checked;
    }
  }
  EXPECT_GE(maps_checked, 2);
}

TEST(SsimTest, MapInteriorMeanIsTheMeanSsim) {
  const Image a = RandomGrayImage(30, 22, 6);
  const Image b = RandomGrayImage(30, 22, 7);
  const Image map = SsimMap(a, b);
  double sum = 0.0;
  int count = 0;
  for (int y = 5; y < 22 - 5; ++y) {
    for (int x = 5; x < 30 - 5; ++x) {
      sum += map.at(x, y);
      ++count;
    }
  }
  EXPECT_NEAR(sum / count, Ssim(a, b), 1e-6);
}

TEST(SsimTest, SsimAgainstEqualsSsimBitForBit) {
  const Image center = RandomGrayImage(48, 36, 8);
  const Image plus = RandomGrayImage(48, 36, 10);
  const Image minus = RandomGrayImage(48, 36, 11);
  const std::vector<double> values = SsimAgainst(center, {&plus, &minus, &center});
  ASSERT_EQ(values.size(), 3u);
  EXPECT_EQ(values[0], Ssim(center, plus));
  EXPECT_EQ(values[1], Ssim(center, minus));
  EXPECT_NEAR(values[2], 1.0, 1e-12);
  EXPECT_TRUE(SsimAgainst(center, {}).empty());
  const Image shorter(48, 35, 1);
  EXPECT_THROW(SsimAgainst(center, {&plus, &shorter}), InputError);
}

TEST(SsimTest, IsDeterministic) {
  const Image a = RandomGrayImage(160, 120, 13);
  const Image b = RandomGrayImage(160, 120, 14);
  const double first = Ssim(a, b);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(Ssim(a, b), first);
}

TEST(SsimTest, RejectsBadInputs) {
  EXPECT_THROW(Ssim(Image(10, 20, 1), Image(10, 20, 1)), InputError);
  EXPECT_THROW(Ssim(Image(20, 20, 1), Image(20, 21, 1)), InputError);
  EXPECT_THROW(Ssim(Image(20, 20, 3), Image(20, 20, 3)), InputError);
  EXPECT_THROW(SsimMap(Image(11, 10, 1), Image(11, 10, 1)), InputError);
  EXPECT_NO_THROW(Ssim(Image(11, 11, 1), Image(11, 11, 1)));
}

}  // namespace
}  // namespace posecompass
