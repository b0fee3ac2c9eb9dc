// The real scenes in the shared data folder: counts, SH degrees, no NaN, and
// the .spz and .splat copies of the guitar against its PLY, up to their
// quantisation. Skips when the folder is absent.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <unordered_map>

#include "posecompass/scene/scene_io.h"
#include "posecompass/scene/scene_test_util.h"

namespace posecompass {
namespace {

std::filesystem::path SharedFile(const std::string& relative) {
  const std::filesystem::path root = testing::SharedData();
  if (root.empty() || !std::filesystem::exists(root / relative)) return {};
  return root / relative;
}

#define SKIP_IF_MISSING(var, relative)                    \
  const std::filesystem::path var = SharedFile(relative); \
  if (var.empty())                                        \
  GTEST_SKIP() << "shared data " << relative << " not found under " << POSECOMPASS_SHARED_DATA

size_t CountNan(const GaussianScene& scene) {
  size_t nan = 0;
  for (const auto* values :
       {&scene.positions, &scene.log_scales, &scene.rotations, &scene.opacity_logits, &scene.sh}) {
    nan += static_cast<size_t>(
        std::count_if(values->begin(), values->end(), [](float v) { return std::isnan(v); }));
  }
  return nan;
}

struct Expected {
  const char* file;
  size_t count;
  int sh_degree;
};

TEST(SharedScenes, CountsDegreesAndNoNan) {
  for (const Expected& e : {Expected{"splats/guitar_full.ply", 90854, 0},
                            Expected{"splats/guitar_inria_15k.ply", 15000, 3},
                            Expected{"garden/garden_points.ply", 138766, 0},
                            Expected{"splats/guitar.spz", 90854, 0},
                            Expected{"splats/guitar.splat", 90854, 0}}) {
    const std::filesystem::path path = SharedFile(e.file);
    if (path.empty()) GTEST_SKIP() << "shared data " << e.file << " not found";
    SceneReadSummary summary;
    const GaussianScene scene = ReadScene(path, {}, &summary);
    EXPECT_EQ(scene.size(), e.count) << e.file;
    EXPECT_EQ(summary.gaussians, e.count) << e.file;
    EXPECT_EQ(summary.dropped, 0u) << e.file;
    EXPECT_EQ(scene.sh_degree, e.sh_degree) << e.file;
    EXPECT_EQ(CountNan(scene), 0u) << e.file;
    EXPECT_TRUE(summary.warnings.empty()) << e.file << ": " << summary.warnings.front();
  }
}

TEST(SharedScenes, GuitarPlyRoundTripsThroughTheWriter) {
  SKIP_IF_MISSING(path, "splats/guitar_inria_15k.ply");
  const GaussianScene scene = ReadScene(path);
  testing::ExpectScenesEqual(scene, ReadPlyFromMemory(EncodePly(scene), "again.ply"));
}

// |<a, b>| of the normalised quaternions: 1 for the same rotation.
double QuaternionAgreement(const float* a, const float* b) {
  double dot = 0, na = 0, nb = 0;
  for (int k = 0; k < 4; ++k) {
    dot += static_cast<double>(a[k]) * b[k];
    na += static_cast<double>(a[k]) * a[k];
    nb += static_cast<double>(b[k]) * b[k];
  }
  return std::abs(dot) / std::sqrt(na * nb);
}

struct MaxErrors {
  double position = 0, log_scale = 0, opacity = 0, dc = 0, rotation_angle = 0;
  void Add(const GaussianScene& ply,
           size_t i,
           const GaussianScene& other,
           size_t j,
           double scale_lo,
           double scale_hi,
           double dc_lo,
           double dc_hi) {
    for (int a = 0; a < 3; ++a) {
      position = std::max(position,
                          std::abs(double(ply.positions[3 * i + a]) - other.positions[3 * j + a]));
      const double expected = std::clamp<double>(ply.log_scales[3 * i + a], scale_lo, scale_hi);
      log_scale = std::max(log_scale, std::abs(expected - other.log_scales[3 * j + a]));
      const double dc_expected = std::clamp<double>(ply.sh[3 * i + a], dc_lo, dc_hi);
      dc = std::max(dc, std::abs(dc_expected - other.sh[3 * j + a]));
    }
    opacity = std::max(opacity,
                       std::abs(testing::Sigmoid(ply.opacity_logits[i]) -
                                testing::Sigmoid(other.opacity_logits[j])));
    const double agreement =
        std::min(1.0, QuaternionAgreement(&ply.rotations[4 * i], &other.rotations[4 * j]));
    rotation_angle = std::max(rotation_angle, 2.0 * std::acos(agreement));
  }
  void Report(const char* what) const {
    std::printf(
        "%s max errors: position %.3g, log scale %.3g, opacity %.3g, f_dc %.3g, "
        "rotation %.3g rad\n",
        what,
        position,
        log_scale,
        opacity,
        dc,
        rotation_angle);
  }
};

TEST(SharedScenes, GuitarSpzMatchesThePly) {
  SKIP_IF_MISSING(ply_path, "splats/guitar_full.ply");
  SKIP_IF_MISSING(spz_path, "splats/guitar.spz");
  const GaussianScene ply = ReadScene(ply_path);
  const GaussianScene spz = ReadScene(spz_path);
  ASSERT_EQ(ply.size(), spz.size());
  MaxErrors errors;
  // Same order as the PLY. Log scales are stored in [-10, 5.9375], colours
  // as f_dc * 0.15 + 0.5 in a byte.
  for (size_t i = 0; i < ply.size(); ++i) {
    errors.Add(ply, i, spz, i, -10.0, 5.9375, -0.5 / 0.15, 0.5 / 0.15);
  }
  errors.Report("guitar.spz");
  EXPECT_LE(errors.position, 0.5 / 4096 + 1e-6);
  EXPECT_LE(errors.log_scale, 1.0 / 32 + 1e-5);
  EXPECT_LE(errors.opacity, 0.5 / 255 + 1e-6);
  EXPECT_LE(errors.dc, 0.5 / (0.15 * 255) + 1e-5);
  EXPECT_LE(errors.rotation_angle, 0.005);
}

TEST(SharedScenes, GuitarSplatMatchesThePlyByPosition) {
  SKIP_IF_MISSING(ply_path, "splats/guitar_full.ply");
  SKIP_IF_MISSING(splat_path, "splats/guitar.splat");
  const GaussianScene ply = ReadScene(ply_path);
  const GaussianScene splat = ReadScene(splat_path);
  ASSERT_EQ(ply.size(), splat.size());
  // Positions are float32 copies, so equal positions find the match; among
  // Gaussians sharing a position take the one closest in scale.
  const auto key = [](const GaussianScene& s, size_t i) {
    std::string bytes(12, '\0');
    std::memcpy(bytes.data(), &s.positions[3 * i], 12);
    return bytes;
  };
  std::unordered_multimap<std::string, size_t> by_position;
  for (size_t i = 0; i < ply.size(); ++i) by_position.emplace(key(ply, i), i);
  MaxErrors errors;
  size_t unmatched = 0;
  for (size_t j = 0; j < splat.size(); ++j) {
    const auto [begin, end] = by_position.equal_range(key(splat, j));
    if (begin == end) {
      ++unmatched;
      continue;
    }
    size_t best = begin->second;
    double best_distance = 1e30;
    for (auto it = begin; it != end; ++it) {
      double distance = 0;
      for (int a = 0; a < 3; ++a) {
        distance += std::abs(ply.log_scales[3 * it->second + a] - splat.log_scales[3 * j + a]);
      }
      if (distance < best_distance) best_distance = distance, best = it->second;
    }
    // Colour 0.5 + C0 f_dc is clamped to [0, 1] before it becomes a byte.
    const double c0 = 0.28209479177387814;
    errors.Add(ply, best, splat, j, -1e30, 1e30, -0.5 / c0, 0.5 / c0);
  }
  errors.Report("guitar.splat");
  EXPECT_EQ(unmatched, 0u);
  EXPECT_EQ(errors.position, 0.0);
  EXPECT_LE(errors.log_scale, 1e-5);
  EXPECT_LE(errors.opacity, 1.0 / 255 + 1e-6);
  EXPECT_LE(errors.dc, 1.0 / (255 * 0.28209479177387814) + 1e-5);
  EXPECT_LE(errors.rotation_angle, 0.05);
}

}  // namespace
}  // namespace posecompass
