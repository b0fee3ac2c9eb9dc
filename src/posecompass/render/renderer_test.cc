#include "posecompass/render/renderer.h"

#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "posecompass/render/render_test_util.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

using render_test::LookAt;
using render_test::RandomScene;
using render_test::SameBits;
using render_test::TestCamera;

// A camera that sees the random scene a little from the side.
Pose SideView() { return LookAt(Eigen::Vector3d(1.5, -0.7, -0.5), Eigen::Vector3d(0, 0, 5)); }

void ExpectSameFrame(const RenderResult& a, const RenderResult& b, const std::string& what) {
  EXPECT_TRUE(SameBits(a.rgb, b.rgb)) << what << ": rgb differs";
  EXPECT_TRUE(SameBits(a.alpha, b.alpha)) << what << ": alpha differs";
  EXPECT_TRUE(SameBits(a.depth, b.depth)) << what << ": depth differs";
  EXPECT_EQ(a.stats.blends, b.stats.blends) << what;
  EXPECT_EQ(a.stats.visible, b.stats.visible) << what;
}

TEST(RenderOptionsTest, CheckRejectsNonsense) {
  RenderOptions options;
  EXPECT_NO_THROW(options.Check());
  options.tile_width = 0;
  options.tile_height = 16;
  EXPECT_THROW(options.Check(), InputError);
  options = RenderOptions{};
  options.tile_height = 300;
  EXPECT_THROW(options.Check(), InputError);
  options = RenderOptions{};
  options.threads = -1;
  EXPECT_THROW(options.Check(), InputError);
  options = RenderOptions{};
  options.near_plane = 0.0;
  EXPECT_THROW(options.Check(), InputError);
  options = RenderOptions{};
  options.background[1] = std::nanf("");
  EXPECT_THROW(options.Check(), InputError);
  EXPECT_THROW(Renderer{options}, InputError);
}

TEST(RendererTest, SameBitsForAnyTileSizeThreadCountAndSimdLevel) {
  const GaussianScene scene = RandomScene(11, 3000, 3);
  const PreparedScene prepared(scene);
  const Intrinsics camera = TestCamera(101, 67, 90.0);  // sizes that no tile divides
  RenderOptions base;
  base.threads = 1;
  base.simd = SimdLevel::kScalar;
  base.tile_width = 256;
  base.tile_height = 256;
  Renderer reference_renderer(base);
  const RenderResult reference = reference_renderer.Render(prepared, SideView(), camera);
  ASSERT_GT(reference.stats.blends, 10000u);

  // {0, 0}: chosen per frame from the thread count.
  const int tile_sizes[][2] = {
      {0, 0}, {1, 1}, {3, 5}, {8, 8}, {16, 16}, {13, 7}, {32, 32}, {64, 16}};
  for (SimdLevel level : {SimdLevel::kScalar, SimdLevel::kAvx2, SimdLevel::kAvx512}) {
    if (!SimdLevelAvailable(level)) continue;
    for (const auto& tile : tile_sizes) {
      for (int threads : {1, 2, 4}) {
        RenderOptions options = base;
        options.simd = level;
        options.tile_width = tile[0];
        options.tile_height = tile[1];
        options.threads = threads;
        Renderer renderer(options);
        const RenderResult result = renderer.Render(prepared, SideView(), camera);
        ExpectSameFrame(
            result,
            reference,
            fmt::format(
                "{} tile {}x{} threads {}", SimdLevelName(level), tile[0], tile[1], threads));
      }
    }
  }
}

TEST(RendererTest, BatchModesGiveTheSameFrames) {
  const PreparedScene prepared(RandomScene(12, 2000, 1));
  const Intrinsics camera = TestCamera(64, 48, 60.0);
  std::vector<Pose> poses;
  for (int i = 0; i < 7; ++i) {
    poses.push_back(LookAt(Eigen::Vector3d(0.3 * i - 1.0, -0.2, -0.5), Eigen::Vector3d(0, 0, 5)));
  }
  RenderOptions options;
  options.threads = 1;
  Renderer single(options);
  std::vector<RenderResult> expected;
  single.RenderBatch(prepared, poses, camera, &expected);
  ASSERT_EQ(expected.size(), poses.size());

  for (BatchParallelism mode :
       {BatchParallelism::kWithinFrame, BatchParallelism::kAcrossFrames, BatchParallelism::kAuto}) {
    options.threads = 2;
    options.batch = mode;
    Renderer renderer(options);
    std::vector<RenderResult> batch;
    renderer.RenderBatch(prepared, poses, camera, &batch);
    std::vector<RenderResult> each(poses.size());
    std::vector<int> calls(poses.size(), 0);
    renderer.RenderEach(prepared, poses, camera, [&](size_t i, const RenderResult& frame) {
      ++calls[i];
      each[i] = frame;
    });
    for (size_t i = 0; i < poses.size(); ++i) {
      EXPECT_EQ(calls[i], 1);
      ExpectSameFrame(batch[i], expected[i], fmt::format("batch frame {}", i));
      ExpectSameFrame(each[i], expected[i], fmt::format("each frame {}", i));
    }
  }
}

TEST(RendererTest, RepeatedRendersReuseBuffers) {
  const PreparedScene prepared(RandomScene(13, 4000, 0));
  const Intrinsics camera = TestCamera(80, 60, 70.0);
  std::vector<Pose> poses;
  for (int i = 0; i < 12; ++i) {
    poses.push_back(LookAt(Eigen::Vector3d(0.2 * i - 1.2, 0.1, -0.3), Eigen::Vector3d(0, 0, 5)));
  }
  RenderOptions options;
  options.threads = 1;
  Renderer renderer(options);
  RenderResult result;
  for (const Pose& pose : poses) renderer.Render(prepared, pose, camera, &result);
  const size_t bytes = renderer.WorkingSetBytes();
  const float* rgb = result.rgb.data.data();
  ASSERT_GT(bytes, 0u);
  for (int pass = 0; pass < 3; ++pass) {
    for (const Pose& pose : poses) renderer.Render(prepared, pose, camera, &result);
  }
  EXPECT_EQ(renderer.WorkingSetBytes(), bytes);
  EXPECT_EQ(result.rgb.data.data(), rgb);
  // One frame's working set: the projected records (64 bytes per prepared
  // Gaussian) with their tile ranges and keys, the tile lists and the tile state.
  EXPECT_LT(bytes, 100 * prepared.padded_size() + 16 * result.stats.tile_entries + (1u << 20));

  size_t each_bytes = 0;
  for (int pass = 0; pass < 2; ++pass) {
    renderer.RenderEach(prepared, poses, camera, [](size_t, const RenderResult&) {});
    if (pass == 0) each_bytes = renderer.WorkingSetBytes();
  }
  EXPECT_EQ(renderer.WorkingSetBytes(), each_bytes);

  // With more threads the per-thread buffers are one per thread at most,
  // however often TBB moves work between its threads.
  for (BatchParallelism mode : {BatchParallelism::kWithinFrame, BatchParallelism::kAcrossFrames}) {
    options.threads = 2;
    options.batch = mode;
    Renderer parallel(options);
    for (int pass = 0; pass < 5; ++pass) {
      parallel.RenderEach(prepared, poses, camera, [](size_t, const RenderResult&) {});
    }
    EXPECT_LT(parallel.WorkingSetBytes(), 2 * each_bytes + (1u << 20));
  }
}

TEST(RendererTest, StatsAreConsistent) {
  const PreparedScene prepared(RandomScene(14, 1500, 2));
  Renderer renderer(RenderOptions{});
  const RenderResult result = renderer.Render(prepared, SideView(), TestCamera(64, 64, 64.0));
  EXPECT_EQ(result.stats.gaussians, prepared.size());
  EXPECT_LE(result.stats.visible, prepared.size());
  EXPECT_GE(result.stats.tile_entries, result.stats.visible);
  EXPECT_GT(result.stats.blends, 0u);
  EXPECT_GE(result.stats.total_ms, result.stats.blend_ms);
}

TEST(RendererTest, EmptySceneGivesBackground) {
  GaussianScene scene;
  const PreparedScene prepared(scene);
  RenderOptions options;
  options.background = {0.25f, 0.5f, 1.0f};
  Renderer renderer(options);
  const RenderResult result = renderer.Render(prepared, Pose::Identity(), TestCamera(9, 7, 10.0));
  for (int y = 0; y < 7; ++y) {
    for (int x = 0; x < 9; ++x) {
      EXPECT_EQ(result.rgb.at(x, y, 0), 0.25f);
      EXPECT_EQ(result.rgb.at(x, y, 2), 1.0f);
      EXPECT_EQ(result.alpha.at(x, y), 0.0f);
      EXPECT_EQ(result.depth.at(x, y), 0.0f);
    }
  }
  EXPECT_EQ(result.stats.blends, 0u);
}

TEST(PreparedSceneTest, ActivatesAndDropsInvisibleGaussians) {
  GaussianScene scene = RandomScene(15, 200, 1);
  scene.opacity_logits[3] = -std::numeric_limits<float>::infinity();
  scene.opacity_logits[4] = -6.0f;  // sigmoid = 0.0025 < 1/255
  scene.opacity_logits[5] = std::numeric_limits<float>::infinity();
  const PreparedScene prepared(scene);
  EXPECT_EQ(prepared.source_size(), 200u);
  EXPECT_EQ(prepared.padded_size() % PreparedScene::kPadding, 0u);
  for (size_t i = 0; i < prepared.size(); ++i) {
    const std::uint32_t s = prepared.source_index()[i];
    EXPECT_NE(s, 3u);
    EXPECT_NE(s, 4u);
    EXPECT_GE(prepared.value(i, PreparedScene::kOpacity), 1.0f / 255.0f);
    if (s == 5) {
      EXPECT_EQ(prepared.value(i, PreparedScene::kOpacity), 1.0f);
    }
    EXPECT_EQ(prepared.value(i, PreparedScene::kX), scene.positions[3 * s]);
    // Covariances are positive definite: positive diagonal.
    EXPECT_GT(prepared.value(i, PreparedScene::kCovXX), 0.0f);
    EXPECT_GT(prepared.value(i, PreparedScene::kCovZZ), 0.0f);
  }
  for (size_t i = prepared.size(); i < prepared.padded_size(); ++i) {
    EXPECT_EQ(prepared.value(i, PreparedScene::kOpacity), 0.0f);
  }
  GaussianScene bad = scene;
  bad.sh.pop_back();
  EXPECT_THROW(PreparedScene{bad}, InputError);
  bad = scene;
  bad.sh_degree = 4;
  EXPECT_THROW(PreparedScene{bad}, InputError);
}

}  // namespace
}  // namespace posecompass
