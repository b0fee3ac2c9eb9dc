// The renderer on the shared real splats: agreement with the reference renderer,
// thread/tile independence, and .splat / .spz against the PLY they came from.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/render/reference_renderer.h"
#include "posecompass/render/render_test_util.h"
#include "posecompass/render/renderer.h"
#include "posecompass/scene/scene_io.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using render_test::FractionWithin;
using render_test::SameBits;

const fs::path kSplats = render_test::SharedData() / "splats";
const fs::path kGarden = render_test::SharedData() / "garden";

#define SKIP_WITHOUT(file)                                             \
  if (!fs::exists(file)) {                                             \
    GTEST_SKIP() << "shared data absent: " << fs::path(file).string(); \
  }

struct Frames {
  std::vector<Pose> poses;
  Intrinsics camera;
};

Frames GuitarFrames(int width) {
  return {ReadPoseTable(kSplats / "guitar_orbit.csv").poses,
          ReadCamera(kSplats / "guitar_camera.json").ScaledToWidth(width)};
}

// Renders `poses` with both renderers and checks >= 99.9 % of colour and
// alpha values within 1/255.
void ExpectAgreesWithReference(const GaussianScene& scene,
                               const std::vector<Pose>& poses,
                               const Intrinsics& camera) {
  const PreparedScene prepared(scene);
  Renderer renderer(RenderOptions{});
  for (size_t i = 0; i < poses.size(); ++i) {
    const RenderResult fast = renderer.Render(prepared, poses[i], camera);
    const ReferenceImage reference = ReferenceRender(scene, poses[i], camera);
    EXPECT_GE(FractionWithin(fast.rgb, reference.rgb, 1.0 / 255.0), 0.999) << "pose " << i;
    EXPECT_GE(FractionWithin(fast.alpha, reference.alpha, 1.0 / 255.0), 0.999) << "pose " << i;
    EXPECT_GT(fast.stats.blends, 10000u);
    EXPECT_NEAR(
        static_cast<double>(fast.stats.blends) / static_cast<double>(reference.total_blends),
        1.0,
        2e-3)
        << "pose " << i;
  }
}

TEST(RealDataTest, GuitarFullAgreesWithReference) {
  SKIP_WITHOUT(kSplats / "guitar_full.ply");
  const Frames frames = GuitarFrames(160);
  ExpectAgreesWithReference(
      ReadScene(kSplats / "guitar_full.ply"), {frames.poses[0], frames.poses[20]}, frames.camera);
}

TEST(RealDataTest, GuitarInria15kAgreesWithReference) {
  SKIP_WITHOUT(kSplats / "guitar_inria_15k.ply");
  const GaussianScene scene = ReadScene(kSplats / "guitar_inria_15k.ply");
  ASSERT_EQ(scene.sh_degree, 3);
  const Frames frames = GuitarFrames(160);
  ExpectAgreesWithReference(
      scene, {frames.poses[4], frames.poses[20], frames.poses[31]}, frames.camera);
}

TEST(RealDataTest, GardenAgreesWithReference) {
  SKIP_WITHOUT(kGarden / "garden_points.ply");
  const GaussianScene scene = ReadScene(kGarden / "garden_points.ply");
  const std::vector<Pose> views = ReadPoseTable(kGarden / "views.csv").poses;
  // 648x420 scaled by 1/4: an off-centre principal point and a dense scene.
  const Intrinsics camera = ReadCamera(kGarden / "camera.json").Scaled(0.25);
  ExpectAgreesWithReference(scene, {views[0], views[2]}, camera);
}

TEST(RealDataTest, GuitarIsTheSameForAnyThreadCountAndTileSize) {
  SKIP_WITHOUT(kSplats / "guitar_full.ply");
  const PreparedScene prepared(ReadScene(kSplats / "guitar_full.ply"));
  const Frames frames = GuitarFrames(320);
  RenderOptions options;
  options.threads = 1;
  options.simd = SimdLevel::kScalar;
  const RenderResult expected = Renderer(options).Render(prepared, frames.poses[7], frames.camera);
  for (int threads : {1, 2, 4}) {
    for (int tile : {0, 8, 16, 64}) {
      options.threads = threads;
      options.tile_width = options.tile_height = tile;
      options.simd = SimdLevel::kBest;
      const RenderResult result =
          Renderer(options).Render(prepared, frames.poses[7], frames.camera);
      EXPECT_TRUE(SameBits(result.rgb, expected.rgb)) << threads << " threads, tile " << tile;
      EXPECT_TRUE(SameBits(result.depth, expected.depth)) << threads << " threads, tile " << tile;
      EXPECT_EQ(result.stats.blends, expected.stats.blends);
    }
  }
}

// Mean absolute difference and PSNR (peak 1) of the clamped colours.
struct ImageDifference {
  double mean_abs = 0.0;
  double psnr = 0.0;
};

ImageDifference Difference(const Image& a, const Image& b) {
  double sum_abs = 0.0, sum_sq = 0.0;
  for (size_t i = 0; i < a.data.size(); ++i) {
    const double d =
        std::clamp(double{a.data[i]}, 0.0, 1.0) - std::clamp(double{b.data[i]}, 0.0, 1.0);
    sum_abs += std::abs(d);
    sum_sq += d * d;
  }
  const double n = static_cast<double>(a.data.size());
  return {sum_abs / n, 10.0 * std::log10(1.0 / std::max(sum_sq / n, 1e-20))};
}

// .splat stores colour and opacity in 8 bits and rotations in 8 bits per
// component; .spz quantises positions, scales, rotations and colours too. Both
// must render like the PLY they were written from, up to that quantisation:
// mean absolute difference below 0.002 and PSNR above 45 dB at 160x120 (the
// shared files give 55-74 dB).
void ExpectMatchesPly(const fs::path& path) {
  SKIP_WITHOUT(kSplats / "guitar_full.ply");
  SKIP_WITHOUT(path);
  const PreparedScene ply(ReadScene(kSplats / "guitar_full.ply"));
  const PreparedScene other(ReadScene(path));
  ASSERT_EQ(other.source_size(), ply.source_size());
  const Frames frames = GuitarFrames(160);
  Renderer renderer(RenderOptions{});
  for (size_t i = 0; i < frames.poses.size(); i += 6) {
    const RenderResult a = renderer.Render(ply, frames.poses[i], frames.camera);
    const RenderResult b = renderer.Render(other, frames.poses[i], frames.camera);
    const ImageDifference rgb = Difference(a.rgb, b.rgb);
    const ImageDifference alpha = Difference(a.alpha, b.alpha);
    EXPECT_LT(rgb.mean_abs, 0.002) << path.filename() << " pose " << i;
    EXPECT_GT(rgb.psnr, 45.0) << path.filename() << " pose " << i;
    EXPECT_LT(alpha.mean_abs, 0.002) << path.filename() << " pose " << i;
    EXPECT_GT(alpha.psnr, 45.0) << path.filename() << " pose " << i;
    ::testing::Test::RecordProperty(
        "psnr_" + path.extension().string().substr(1) + "_" + std::to_string(i),
        std::to_string(rgb.psnr));
  }
}

TEST(RealDataTest, SplatFileRendersLikeThePly) { ExpectMatchesPly(kSplats / "guitar.splat"); }

TEST(RealDataTest, SpzFileRendersLikeThePly) { ExpectMatchesPly(kSplats / "guitar.spz"); }

}  // namespace
}  // namespace posecompass
