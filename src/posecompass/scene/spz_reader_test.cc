// The SPZ reader: versions 2 and 3 (gzip) and 4 (zstd), the frame flip,
// quantisation error bounds, and broken files.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "posecompass/scene/scene_io.h"
#include "posecompass/scene/scene_test_util.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

using testing::EncodeSpz;
using testing::RandomScene;
using testing::Sigmoid;

// Real SH of degree 0..3 at unit direction d, graphdeco-inria's constants and order.
double EvalSh(const float* sh, int k_count, std::array<double, 3> d) {
  const double x = d[0], y = d[1], z = d[2];
  const double basis[16] = {0.28209479177387814,
                            -0.4886025119029199 * y,
                            0.4886025119029199 * z,
                            -0.4886025119029199 * x,
                            1.0925484305920792 * x * y,
                            -1.0925484305920792 * y * z,
                            0.31539156525252005 * (2 * z * z - x * x - y * y),
                            -1.0925484305920792 * x * z,
                            0.5462742152960396 * (x * x - y * y),
                            -0.5900435899266435 * y * (3 * x * x - y * y),
                            2.890611442640554 * x * y * z,
                            -0.4570457994644658 * y * (4 * z * z - x * x - y * y),
                            0.3731763325901154 * z * (2 * z * z - 3 * x * x - 3 * y * y),
                            -0.4570457994644658 * x * (4 * z * z - x * x - y * y),
                            1.445305721320277 * z * (x * x - y * y),
                            -0.5900435899266435 * x * (x * x - 3 * y * y)};
  double sum = 0.0;
  for (int k = 0; k < k_count; ++k) sum += basis[k] * sh[k];
  return sum;
}

using Matrix = std::array<std::array<double, 3>, 3>;

Matrix RotationMatrix(const float* q_wxyz) {
  double w = q_wxyz[0], x = q_wxyz[1], y = q_wxyz[2], z = q_wxyz[3];
  const double n = std::sqrt(w * w + x * x + y * y + z * z);
  w /= n, x /= n, y /= n, z /= n;
  return {{{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
           {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
           {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}}};
}

// Angle between the rotations of two quaternions (either sign).
double RotationAngle(const float* a, const float* b) {
  double dot = 0, na = 0, nb = 0;
  for (int k = 0; k < 4; ++k) {
    dot += static_cast<double>(a[k]) * b[k];
    na += static_cast<double>(a[k]) * a[k];
    nb += static_cast<double>(b[k]) * b[k];
  }
  return 2.0 * std::acos(std::min(1.0, std::abs(dot) / std::sqrt(na * nb)));
}

class SpzRoundTrip : public ::testing::TestWithParam<std::tuple<int, int>> {};

TEST_P(SpzRoundTrip, MatchesUpToQuantisation) {
  const auto [version, degree] = GetParam();
  const GaussianScene scene = RandomScene(200, degree, 40 + version * 4 + degree);
  SceneReadSummary summary;
  const GaussianScene read =
      ReadSpzFromMemory(EncodeSpz(scene, version), "round.spz", {}, &summary);
  ASSERT_EQ(read.size(), scene.size());
  ASSERT_EQ(read.sh_degree, degree);
  EXPECT_EQ(summary.format, SceneFormat::kSpz);
  EXPECT_TRUE(summary.warnings.empty());
  const int k_count = scene.sh_coefficients();
  double max_rotation = 0;
  for (size_t i = 0; i < scene.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(read.positions[3 * i + a], scene.positions[3 * i + a], 0.5 / 4096 + 1e-6);
      EXPECT_NEAR(read.log_scales[3 * i + a], scene.log_scales[3 * i + a], 1.0 / 32 + 1e-5);
    }
    EXPECT_NEAR(
        Sigmoid(read.opacity_logits[i]), Sigmoid(scene.opacity_logits[i]), 0.5 / 255 + 1e-6);
    for (int c = 0; c < 3; ++c) {
      const size_t base = (3 * i + c) * k_count;
      EXPECT_NEAR(read.sh[base], scene.sh[base], 0.5 / (0.15 * 255) + 1e-5);
      for (int k = 1; k < k_count; ++k) {
        EXPECT_NEAR(read.sh[base + k], scene.sh[base + k], 0.5 / 128 + 1e-6) << "k " << k;
      }
    }
    max_rotation =
        std::max(max_rotation, RotationAngle(&read.rotations[4 * i], &scene.rotations[4 * i]));
  }
  // Smallest three: 9 bits a component (|error| <= 6.9e-4 each, and up to three
  // times that in the rebuilt largest one: at most 4.8e-3 rad); version 2's
  // rebuilt w is much coarser near w = 0.
  EXPECT_LT(max_rotation, version >= 3 ? 0.005 : 0.25);
}

INSTANTIATE_TEST_SUITE_P(VersionsAndDegrees,
                         SpzRoundTrip,
                         ::testing::Combine(::testing::Values(2, 3, 4),
                                            ::testing::Values(0, 1, 2, 3)));

// SPZ stores a right-up-back frame: reading negates y and z of positions and
// rotation axes, and flips the SH coefficients so that every colour seen
// along direction d in the PLY frame is the one stored for (x, -y, -z).
TEST(SpzReader, FlipsTheFrameConsistently) {
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> byte(40, 216);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  GaussianScene stored = RandomScene(30, 3, 6);
  for (float& v : stored.positions) v = static_cast<float>(std::round(v * 4096.0)) / 4096.0f;
  for (size_t i = 0; i < stored.sh.size(); ++i) {
    if (i % 16 != 0) stored.sh[i] = (byte(rng) - 128) / 128.0f;  // exactly representable
  }
  const GaussianScene read = ReadSpzFromMemory(EncodeSpz(stored, 3, false), "frame.spz");
  ASSERT_EQ(read.size(), stored.size());
  for (size_t i = 0; i < read.size(); ++i) {
    EXPECT_EQ(read.positions[3 * i], stored.positions[3 * i]);
    EXPECT_EQ(read.positions[3 * i + 1], -stored.positions[3 * i + 1]);
    EXPECT_EQ(read.positions[3 * i + 2], -stored.positions[3 * i + 2]);
    for (int trial = 0; trial < 10; ++trial) {
      std::array<double, 3> d = {normal(rng), normal(rng), normal(rng)};
      const double norm = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      for (double& v : d) v /= norm;
      for (int c = 0; c < 3; ++c) {
        // Leave out the DC term: it is quantised differently and is frame-free.
        std::array<float, 16> read_rest{}, stored_rest{};
        for (int k = 1; k < 16; ++k) {
          read_rest[k] = read.sh[(3 * i + c) * 16 + k];
          stored_rest[k] = stored.sh[(3 * i + c) * 16 + k];
        }
        EXPECT_NEAR(EvalSh(read_rest.data(), 16, d),
                    EvalSh(stored_rest.data(), 16, {d[0], -d[1], -d[2]}),
                    1e-6);
      }
    }
    // R_ply = F R_stored F with F = diag(1, -1, -1).
    const Matrix r_read = RotationMatrix(&read.rotations[4 * i]);
    const Matrix r_stored = RotationMatrix(&stored.rotations[4 * i]);
    const double f[3] = {1, -1, -1};
    for (int row = 0; row < 3; ++row) {
      for (int col = 0; col < 3; ++col) {
        EXPECT_NEAR(r_read[row][col], f[row] * r_stored[row][col] * f[col], 3e-3);
      }
    }
  }
}

TEST(SpzReader, DecodesAKnownSmallestThreeRotation) {
  // One splat, largest component w (index 3); x = +0.5, y = -0.25, z = 0 in
  // the stored frame, magnitudes in units of (1/sqrt 2) / 511.
  GaussianScene scene = RandomScene(1, 0, 1);
  const float w = std::sqrt(1.0f - 0.25f - 0.0625f);
  scene.rotations = {w, 0.5f, -0.25f, 0.0f};
  const GaussianScene read = ReadSpzFromMemory(EncodeSpz(scene, 4, false), "q.spz");
  EXPECT_NEAR(read.rotations[0], w, 2e-3);
  EXPECT_NEAR(read.rotations[1], 0.5f, 1e-3);
  EXPECT_NEAR(read.rotations[2], 0.25f, 1e-3);  // y negated
  EXPECT_NEAR(read.rotations[3], 0.0f, 1e-3);
}

TEST(SpzReader, FullAndZeroAlphaAreInfiniteLogits) {
  GaussianScene scene = RandomScene(2, 0, 2);
  scene.opacity_logits = {40.0f, -40.0f};
  const GaussianScene read = ReadSpzFromMemory(EncodeSpz(scene, 4), "a.spz");
  EXPECT_EQ(read.opacity_logits[0], std::numeric_limits<float>::infinity());
  EXPECT_EQ(read.opacity_logits[1], -std::numeric_limits<float>::infinity());
}

TEST(SpzReader, DegreeFourIsCutToThreeWithAWarning) {
  const size_t dim = 24;
  std::string payload;
  const uint32_t head[3] = {0x5053474e, 3, 1};
  payload.append(reinterpret_cast<const char*>(head), sizeof(head));
  payload += std::string("\x04\x0c\x00\x00", 4);
  payload += std::string(9, '\0') + "\x80" + std::string(3, '\x80') + std::string(3, '\x50');
  payload += std::string("\x00\x00\x00\xc0", 4);  // w largest, others zero
  std::string sh(3 * dim, '\x80');
  sh[3 * 15] = '\xff';  // first degree-4 coefficient, dropped
  sh[3 * 14] = '\xc0';  // last degree-3 coefficient, kept: 0.5
  payload += sh;
  SceneReadSummary summary;
  const GaussianScene read = ReadSpzFromMemory(testing::Gzip(payload), "deg4.spz", {}, &summary);
  ASSERT_EQ(read.sh_degree, 3);
  EXPECT_EQ(read.sh[15], 0.5f);  // coefficient 15 keeps its sign (x (x^2 - 3 y^2) is even)
  ASSERT_EQ(summary.warnings.size(), 1u);
  EXPECT_NE(summary.warnings[0].find("degree 4"), std::string::npos);
}

std::string SpzErrorOf(const std::string& bytes) {
  try {
    ReadSpzFromMemory(bytes, "bad.spz");
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(SpzReader, TruncatedAtEveryOffsetFailsClearly) {
  const GaussianScene scene = RandomScene(20, 1, 7);
  for (int version : {3, 4}) {
    const std::string full = EncodeSpz(scene, version);
    for (size_t size = 0; size < full.size(); ++size) {
      SceneReadSummary summary;
      try {
        ReadSpzFromMemory(full.substr(0, size), "cut.spz", {}, &summary);
        // Only a gzip stream cut inside its 8-byte trailer still holds all the data.
        EXPECT_EQ(version, 3);
        EXPECT_GE(size, full.size() - 8);
        EXPECT_EQ(summary.warnings.size(), 1u);
      } catch (const InputError& error) {
        ASSERT_NE(std::string(error.what()).find("cut.spz"), std::string::npos) << error.what();
      }
    }
  }
}

TEST(SpzReader, TruncationNamesTheAttributeAndSplat) {
  // Build the gzip stream from a shortened payload: 16-byte header, then
  // positions (180 bytes), alphas (20), colours (60)...
  std::string payload(16, '\0');
  const uint32_t head[3] = {0x5053474e, 3, 20};
  std::memcpy(payload.data(), head, sizeof(head));
  payload[13] = 12;
  payload += std::string(180 + 20 + 7 * 3 + 1, '\x10');
  EXPECT_NE(SpzErrorOf(testing::Gzip(payload)).find("the colours of splat 7 of 20"),
            std::string::npos)
      << SpzErrorOf(testing::Gzip(payload));
}

TEST(SpzReader, HostileHeadersAndStreams) {
  const GaussianScene scene = RandomScene(10, 1, 9);
  const std::string v4 = EncodeSpz(scene, 4);
  const auto patched = [&](size_t at, std::string bytes) {
    std::string copy = v4;
    copy.replace(at, bytes.size(), bytes);
    return copy;
  };
  EXPECT_NE(SpzErrorOf(patched(8, std::string("\xff\xff\xff\x7f", 4))).find("more than a"),
            std::string::npos);
  EXPECT_NE(SpzErrorOf(patched(4, std::string("\x05", 1))).find("SPZ version 5"),
            std::string::npos);
  EXPECT_NE(SpzErrorOf(patched(12, std::string("\x05", 1))).find("SH degree 5"), std::string::npos);
  EXPECT_NE(SpzErrorOf(patched(13, std::string("\x30", 1))).find("fractional bits"),
            std::string::npos);
  EXPECT_NE(SpzErrorOf(patched(15, std::string("\x05", 1))).find("5 SPZ streams, expected 6"),
            std::string::npos);
  EXPECT_NE(SpzErrorOf(patched(16, std::string("\xff\xff\x00\x00", 4))).find("table of contents"),
            std::string::npos);
  // Uncompressed size of stream 0 (positions) off by one.
  EXPECT_NE(SpzErrorOf(patched(32 + 8, std::string("\x5b", 1))).find("holds 91 bytes, expected 90"),
            std::string::npos);
  // Compressed size of stream 0 larger than the file.
  EXPECT_NE(SpzErrorOf(patched(32, std::string("\xff\xff\xff", 3))).find("ends early"),
            std::string::npos);
  EXPECT_NE(SpzErrorOf("NGSP").find("header is cut off"), std::string::npos);
  EXPECT_NE(SpzErrorOf("\x1f\x8bxxxxxxxx").find("bad.spz"), std::string::npos);
  EXPECT_NE(SpzErrorOf("NGSX....").find("not an SPZ file"), std::string::npos);
  // A version-1 file (half-float positions) is refused.
  std::string legacy(16, '\0');
  const uint32_t head[3] = {0x5053474e, 1, 1};
  std::memcpy(legacy.data(), head, sizeof(head));
  EXPECT_NE(SpzErrorOf(testing::Gzip(legacy)).find("version 1"), std::string::npos);
}

TEST(SpzReader, CorruptStreamsNeverCrash) {
  const GaussianScene scene = RandomScene(50, 2, 10);
  for (int version : {2, 3, 4}) {
    const std::string full = EncodeSpz(scene, version);
    std::mt19937 rng(version);
    for (int trial = 0; trial < 300; ++trial) {
      std::string copy = full;
      const size_t at = rng() % copy.size();
      copy[at] = static_cast<char>(copy[at] ^ (1 + rng() % 255));
      try {
        ReadSpzFromMemory(copy, "corrupt.spz");
      } catch (const InputError& error) {
        ASSERT_NE(std::string(error.what()).find("corrupt.spz"), std::string::npos);
      }
    }
  }
}

TEST(SpzReader, TrailingDataWarns) {
  const GaussianScene scene = RandomScene(5, 0, 11);
  SceneReadSummary summary;
  ReadSpzFromMemory(EncodeSpz(scene, 4) + "junk", "trail.spz", {}, &summary);
  ASSERT_EQ(summary.warnings.size(), 1u);
  EXPECT_NE(summary.warnings[0].find("4 bytes after"), std::string::npos);
}

}  // namespace
}  // namespace posecompass
