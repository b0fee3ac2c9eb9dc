// The PLY reader on every layout it should accept.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "posecompass/scene/scene_io.h"
#include "posecompass/scene/scene_test_util.h"
#include "posecompass/util/error.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

using testing::ExpectScenesEqual;
using testing::GraphdecoLayout;
using testing::MakePly;
using testing::PlyLayout;
using testing::RandomScene;

GaussianScene Read(const std::string& bytes, SceneReadSummary* summary = nullptr) {
  return ReadPlyFromMemory(bytes, "test.ply", {}, summary);
}

class PlyLayoutTest : public ::testing::TestWithParam<std::tuple<std::string, std::string, int>> {};

TEST_P(PlyLayoutTest, ReadsBackTheSameFloats) {
  const auto& [format, type, degree] = GetParam();
  const GaussianScene scene = RandomScene(23, degree, 7 + degree);
  PlyLayout layout = GraphdecoLayout(degree, type);
  layout.format = format;
  SceneReadSummary summary;
  const GaussianScene read = Read(MakePly(scene, layout), &summary);
  ExpectScenesEqual(scene, read);
  EXPECT_EQ(summary.gaussians, 23u);
  EXPECT_EQ(summary.dropped, 0u);
  EXPECT_EQ(summary.format, SceneFormat::kPly);
  EXPECT_TRUE(summary.warnings.empty());
}

INSTANTIATE_TEST_SUITE_P(
    AllEncodingsTypesAndDegrees,
    PlyLayoutTest,
    ::testing::Combine(::testing::Values("binary_little_endian", "binary_big_endian", "ascii"),
                       ::testing::Values("float", "double", "float32"),
                       ::testing::Values(0, 1, 2, 3)));

TEST(PlyReader, ShuffledPropertyOrder) {
  for (uint32_t seed = 0; seed < 5; ++seed) {
    const GaussianScene scene = RandomScene(11, 3, seed);
    for (const char* format : {"binary_little_endian", "ascii"}) {
      PlyLayout layout = testing::Shuffled(GraphdecoLayout(3), seed);
      layout.format = format;
      ExpectScenesEqual(scene, Read(MakePly(scene, layout)));
    }
  }
}

TEST(PlyReader, SplatTransformLayout) {
  const GaussianScene scene = RandomScene(9, 0, 3);
  ExpectScenesEqual(scene, Read(MakePly(scene, testing::SplatTransformLayout())));
}

TEST(PlyReader, IgnoresExtraPropertiesOfAnyTypeAndListsInTheVertex) {
  const GaussianScene scene = RandomScene(10, 1, 5);
  for (const char* format : {"binary_little_endian", "binary_big_endian", "ascii"}) {
    PlyLayout layout = GraphdecoLayout(1);
    layout.format = format;
    layout.vertex.insert(layout.vertex.begin() + 2, {"uchar", "red"});
    layout.vertex.insert(layout.vertex.begin() + 5, {"short", "label"});
    layout.vertex.push_back({"double", "confidence"});
    layout.vertex.push_back({"int", "track", true, "ushort"});
    layout.vertex.insert(layout.vertex.begin(), {"uint", "id"});
    layout.vertex.insert(layout.vertex.begin(), {"char", "flag"});
    ExpectScenesEqual(scene, Read(MakePly(scene, layout)));
  }
}

TEST(PlyReader, SkipsOtherElementsBeforeAndAfter) {
  const GaussianScene scene = RandomScene(8, 2, 6);
  for (const char* format : {"binary_little_endian", "binary_big_endian", "ascii"}) {
    PlyLayout layout = GraphdecoLayout(2);
    layout.format = format;
    layout.before.push_back({"camera", 2, {{"float", "fx"}, {"double", "k1"}, {"uchar", "id"}}});
    layout.before.push_back({"empty", 1000000, {}});
    layout.after.push_back({"face", 5, {{"int", "vertex_indices", true, "uchar"}}});
    layout.after.push_back(
        {"edge", 3, {{"int", "vertex1"}, {"uint", "ids", true, "uint"}, {"short", "w"}}});
    ExpectScenesEqual(scene, Read(MakePly(scene, layout)));
  }
}

TEST(PlyReader, CommentsObjInfoAndCrlfHeader) {
  const GaussianScene scene = RandomScene(4, 0, 8);
  PlyLayout layout = GraphdecoLayout(0);
  layout.comments = {"written by a test", "another comment"};
  layout.crlf = true;
  std::string bytes = MakePly(scene, layout);
  bytes.insert(bytes.find("element"), "obj_info something\r\n");
  ExpectScenesEqual(scene, Read(bytes));
}

TEST(PlyReader, AsciiWithCrlfDataLinesAndBlankLines) {
  const GaussianScene scene = RandomScene(5, 1, 9);
  PlyLayout layout = GraphdecoLayout(1);
  layout.format = "ascii";
  std::string bytes = MakePly(scene, layout);
  std::string crlf;
  for (char c : bytes) {
    if (c == '\n') crlf += "\r";
    crlf += c;
  }
  crlf += "\n  \n";
  ExpectScenesEqual(scene, Read(crlf));
}

TEST(PlyReader, AcceptsInfiniteOpacityLogits) {
  GaussianScene scene = RandomScene(6, 0, 10);
  scene.opacity_logits[1] = std::numeric_limits<float>::infinity();
  scene.opacity_logits[4] = -std::numeric_limits<float>::infinity();
  for (const char* format : {"binary_little_endian", "ascii"}) {
    for (const char* type : {"float", "double"}) {
      PlyLayout layout = GraphdecoLayout(0, type);
      layout.format = format;
      SceneReadSummary summary;
      const GaussianScene read = Read(MakePly(scene, layout), &summary);
      ExpectScenesEqual(scene, read);
      EXPECT_EQ(summary.dropped, 0u);
    }
  }
}

TEST(PlyReader, EmptyVertexElementWarns) {
  const GaussianScene scene = RandomScene(0, 0, 1);
  SceneReadSummary summary;
  EXPECT_EQ(Read(MakePly(scene, GraphdecoLayout(0)), &summary).size(), 0u);
  EXPECT_EQ(summary.warnings.size(), 1u);
}

TEST(PlyReader, DropInvalidSkipsBadGaussiansAndKeepsOrder) {
  GaussianScene scene = RandomScene(10, 1, 11);
  GaussianScene expected = scene;
  scene.positions[3 * 2 + 1] = std::numeric_limits<float>::quiet_NaN();
  scene.log_scales[3 * 5] = std::numeric_limits<float>::infinity();
  scene.sh[(3 * 7 + 2) * 4 + 3] = -std::numeric_limits<float>::infinity();
  scene.opacity_logits[8] = std::numeric_limits<float>::quiet_NaN();
  // Expected: Gaussians 0 1 3 4 6 9.
  GaussianScene kept;
  kept.sh_degree = 1;
  for (size_t i : {0, 1, 3, 4, 6, 9}) {
    kept.positions.insert(kept.positions.end(),
                          expected.positions.begin() + 3 * i,
                          expected.positions.begin() + 3 * i + 3);
    kept.log_scales.insert(kept.log_scales.end(),
                           expected.log_scales.begin() + 3 * i,
                           expected.log_scales.begin() + 3 * i + 3);
    kept.rotations.insert(kept.rotations.end(),
                          expected.rotations.begin() + 4 * i,
                          expected.rotations.begin() + 4 * i + 4);
    kept.opacity_logits.push_back(expected.opacity_logits[i]);
    kept.sh.insert(kept.sh.end(), expected.sh.begin() + 12 * i, expected.sh.begin() + 12 * i + 12);
  }
  for (const char* format : {"binary_little_endian", "ascii"}) {
    PlyLayout layout = GraphdecoLayout(1);
    layout.format = format;
    const std::string bytes = MakePly(scene, layout);
    EXPECT_THROW(Read(bytes), InputError);
    SceneReadOptions options;
    options.drop_invalid = true;
    SceneReadSummary summary;
    const GaussianScene read = ReadPlyFromMemory(bytes, "test.ply", options, &summary);
    ExpectScenesEqual(kept, read);
    EXPECT_EQ(summary.gaussians, 6u);
    EXPECT_EQ(summary.dropped, 4u);
    ASSERT_EQ(summary.warnings.size(), 1u);
    EXPECT_NE(summary.warnings[0].find("vertex 2: y is nan"), std::string::npos)
        << summary.warnings[0];
  }
}

TEST(SceneIo, FormatNamesRoundTrip) {
  for (SceneFormat format :
       {SceneFormat::kAuto, SceneFormat::kPly, SceneFormat::kSplat, SceneFormat::kSpz}) {
    EXPECT_EQ(ParseSceneFormat(SceneFormatName(format)), format);
  }
  EXPECT_THROW(ParseSceneFormat("obj", "--scene-format"), InputError);
}

TEST(SceneIo, DetectsTheFormatFromExtensionThenMagic) {
  const GaussianScene scene = RandomScene(3, 0, 12);
  const std::string ply = MakePly(scene, GraphdecoLayout(0));
  SceneReadSummary summary;
  ReadSceneFromMemory(ply, "noextension", {}, &summary);
  EXPECT_EQ(summary.format, SceneFormat::kPly);
  ReadSceneFromMemory(testing::EncodeSpz(scene, 4), "scene.bin", {}, &summary);
  EXPECT_EQ(summary.format, SceneFormat::kSpz);
  ReadSceneFromMemory(testing::EncodeSpz(scene, 3), "scene.SPZ", {}, &summary);
  EXPECT_EQ(summary.format, SceneFormat::kSpz);
  // One splat: position and scale all 1.0f, colour, opacity and rotation bytes 0xc0.
  std::string splat;
  for (int a = 0; a < 6; ++a) splat += std::string("\x00\x00\x80\x3f", 4);
  splat += std::string(8, '\xc0');
  ReadSceneFromMemory(splat + splat, "scene.splat", {}, &summary);
  EXPECT_EQ(summary.format, SceneFormat::kSplat);
  EXPECT_EQ(summary.gaussians, 2u);
  SceneReadOptions forced;
  forced.format = SceneFormat::kSplat;
  ReadSceneFromMemory(splat, "scene.ply", forced, &summary);
  EXPECT_EQ(summary.format, SceneFormat::kSplat);
}

TEST(SceneIo, ReadsFromAFile) {
  const GaussianScene scene = RandomScene(12, 2, 13);
  const TempFolder dir("scene_read");
  WritePly(dir / "scene.ply", scene);
  SceneReadSummary summary;
  ExpectScenesEqual(scene, ReadScene(dir / "scene.ply", {}, &summary));
  EXPECT_EQ(summary.gaussians, 12u);
}

}  // namespace
}  // namespace posecompass
