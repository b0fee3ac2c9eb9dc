// The PLY writer: graphdeco-inria layout, exact round trip, atomic writes.
#include <gtest/gtest.h>

#include <cstring>
#include <limits>

#include "posecompass/scene/scene_io.h"
#include "posecompass/scene/scene_test_util.h"
#include "posecompass/util/error.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

TEST(PlyWriter, RoundTripGivesIdenticalFloats) {
  for (int degree = 0; degree <= 3; ++degree) {
    GaussianScene scene = testing::RandomScene(31, degree, 100 + degree);
    scene.opacity_logits[3] = std::numeric_limits<float>::infinity();
    scene.opacity_logits[4] = -std::numeric_limits<float>::infinity();
    scene.positions[5] = std::numeric_limits<float>::denorm_min();
    scene.log_scales[7] = -0.0f;
    const GaussianScene read = ReadPlyFromMemory(EncodePly(scene), "round.ply");
    testing::ExpectScenesEqual(scene, read);
  }
}

TEST(PlyWriter, WritesTheGraphdecoLayout) {
  const GaussianScene scene = testing::RandomScene(2, 3, 1);
  const std::string bytes = EncodePly(scene);
  std::string expected = "ply\nformat binary_little_endian 1.0\nelement vertex 2\n";
  for (const char* name : {"x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2"}) {
    expected += std::string("property float ") + name + "\n";
  }
  for (int j = 0; j < 45; ++j) expected += "property float f_rest_" + std::to_string(j) + "\n";
  for (const char* name :
       {"opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"}) {
    expected += std::string("property float ") + name + "\n";
  }
  expected += "end_header\n";
  ASSERT_EQ(bytes.substr(0, expected.size()), expected);
  EXPECT_EQ(bytes.size(), expected.size() + 2 * 62 * sizeof(float));
  const GaussianScene read = ReadPlyFromMemory(bytes, "layout.ply");
  testing::ExpectScenesEqual(scene, read);
  float nx = 1.0f;
  std::memcpy(&nx, bytes.data() + expected.size() + 3 * sizeof(float), sizeof(float));
  EXPECT_EQ(nx, 0.0f);
}

TEST(PlyWriter, WritesAtomicallyToAFile) {
  const TempFolder dir("ply_writer");
  const GaussianScene scene = testing::RandomScene(40, 1, 2);
  WritePly(dir / "out.ply", scene);
  testing::ExpectScenesEqual(scene, ReadScene(dir / "out.ply"));
  size_t files = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir.path()))
    ++files;
  EXPECT_EQ(files, 1u);  // no temporary left behind
  EXPECT_THROW(WritePly(dir / "missing_folder" / "out.ply", scene), InputError);
}

TEST(PlyWriter, RejectsInconsistentScenes) {
  GaussianScene scene = testing::RandomScene(3, 1, 3);
  scene.sh.pop_back();
  EXPECT_THROW(EncodePly(scene), InputError);
  scene = testing::RandomScene(3, 1, 3);
  scene.sh_degree = 4;
  EXPECT_THROW(EncodePly(scene), InputError);
}

}  // namespace
}  // namespace posecompass
