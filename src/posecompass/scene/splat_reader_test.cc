// The antimatter15 .splat reader.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "posecompass/scene/scene_io.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

constexpr double kC0 = 0.28209479177387814;

struct Record {
  float position[3];
  float scale[3];
  uint8_t rgba[4];
  uint8_t rotation[4];
};
static_assert(sizeof(Record) == 32);

std::string Bytes(const std::vector<Record>& records) {
  std::string bytes(records.size() * sizeof(Record), '\0');
  std::memcpy(bytes.data(), records.data(), bytes.size());
  return bytes;
}

Record Typical() {
  return {{0.5f, -1.25f, 3.0f}, {0.01f, 0.2f, 1.0f}, {255, 0, 128, 200}, {255, 128, 0, 64}};
}

TEST(SplatReader, DecodesEveryField) {
  Record second = Typical();
  second.rgba[3] = 0;
  SceneReadSummary summary;
  const GaussianScene scene =
      ReadSplatFromMemory(Bytes({Typical(), second}), "a.splat", {}, &summary);
  ASSERT_EQ(scene.size(), 2u);
  EXPECT_EQ(summary.format, SceneFormat::kSplat);
  EXPECT_EQ(scene.sh_degree, 0);
  EXPECT_EQ(scene.positions[0], 0.5f);
  EXPECT_EQ(scene.positions[1], -1.25f);
  EXPECT_EQ(scene.positions[2], 3.0f);
  EXPECT_FLOAT_EQ(scene.log_scales[0], std::log(0.01f));
  EXPECT_FLOAT_EQ(scene.log_scales[1], std::log(0.2f));
  EXPECT_EQ(scene.log_scales[2], 0.0f);
  // colour = 0.5 + C0 * f_dc
  EXPECT_NEAR(0.5 + kC0 * scene.sh[0], 1.0, 1e-6);
  EXPECT_NEAR(0.5 + kC0 * scene.sh[1], 0.0, 1e-6);
  EXPECT_NEAR(0.5 + kC0 * scene.sh[2], 128.0 / 255.0, 1e-6);
  EXPECT_NEAR(1.0 / (1.0 + std::exp(-scene.opacity_logits[0])), 200.0 / 255.0, 1e-6);
  EXPECT_EQ(scene.opacity_logits[1], -std::numeric_limits<float>::infinity());
  // rotation w x y z = (b - 128) / 128
  EXPECT_FLOAT_EQ(scene.rotations[0], 127.0f / 128.0f);
  EXPECT_EQ(scene.rotations[1], 0.0f);
  EXPECT_EQ(scene.rotations[2], -1.0f);
  EXPECT_EQ(scene.rotations[3], -0.5f);
}

TEST(SplatReader, FullOpacityIsInfiniteLogit) {
  Record record = Typical();
  record.rgba[3] = 255;
  const GaussianScene scene = ReadSplatFromMemory(Bytes({record}), "a.splat");
  EXPECT_EQ(scene.opacity_logits[0], std::numeric_limits<float>::infinity());
}

TEST(SplatReader, SizeNotAMultipleOf32IsAnError) {
  const std::string bytes = Bytes({Typical(), Typical()});
  for (size_t size : {1, 31, 33, 63}) {
    try {
      ReadSplatFromMemory(bytes.substr(0, size), "cut.splat");
      FAIL() << size;
    } catch (const InputError& error) {
      EXPECT_NE(std::string(error.what()).find("cut.splat"), std::string::npos);
      EXPECT_NE(std::string(error.what()).find("splat " + std::to_string(size / 32)),
                std::string::npos)
          << error.what();
    }
  }
  EXPECT_EQ(ReadSplatFromMemory("", "empty.splat").size(), 0u);
}

TEST(SplatReader, InvalidValuesFailOrAreDropped) {
  Record nan_position = Typical();
  nan_position.position[1] = std::numeric_limits<float>::quiet_NaN();
  Record zero_scale = Typical();
  zero_scale.scale[2] = 0.0f;
  Record negative_scale = Typical();
  negative_scale.scale[0] = -1.0f;
  Record zero_rotation = Typical();
  std::memset(zero_rotation.rotation, 128, 4);
  const std::string bytes =
      Bytes({Typical(), nan_position, zero_scale, negative_scale, zero_rotation, Typical()});
  try {
    ReadSplatFromMemory(bytes, "bad.splat");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("bad.splat: splat 1: y is nan"), std::string::npos)
        << error.what();
  }
  SceneReadOptions options;
  options.drop_invalid = true;
  SceneReadSummary summary;
  const GaussianScene scene = ReadSplatFromMemory(bytes, "bad.splat", options, &summary);
  EXPECT_EQ(scene.size(), 2u);
  EXPECT_EQ(summary.dropped, 4u);
  EXPECT_EQ(summary.gaussians, 2u);
}

}  // namespace
}  // namespace posecompass
