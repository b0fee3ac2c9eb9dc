#include "posecompass/observability/observability.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <functional>

#include "posecompass/synth/degradations.h"
#include "posecompass/synth/gaussian_patches.h"
#include "posecompass/util/error.h"
#include "posecompass/util/random.h"

namespace posecompass {
namespace {

// A textured wall at z = 1.5 m in front of cameras looking along +z (OpenCV
// axes); its left half (x < 0) is well reconstructed, and `degrade` damages
// the right half (x > 0).
GaussianScene WallScene(const std::function<void(GaussianScene*)>& degrade) {
  GaussianScene scene;
  TexturedPatch wall;
  wall.origin = Eigen::Vector3d(-3.0, -2.0, 1.5);  // wide enough that no view sees an edge
  wall.width = 6.0;
  wall.height = 4.0;
  wall.texture = NoiseTexture(Eigen::Vector3f(0.9f, 0.8f, 0.7f), 0.18, 7);
  SplatOptions splat;
  splat.spacing = 0.015;
  AddPatchGaussians(wall, splat, &scene);
  if (degrade) degrade(&scene);
  return scene;
}

bool RightHalf(const Eigen::Vector3f& p) { return p.x() > 0.05f; }

const Intrinsics kCamera{600, 600, 320, 240, 640, 480};

// Cameras 1.5 m from the wall facing it, around x = -1 (good side) or +1.
std::vector<Pose> CamerasFacing(double x, int count, uint64_t seed) {
  std::vector<Pose> poses;
  for (int i = 0; i < count; ++i) {
    CounterRng rng(seed, static_cast<uint64_t>(i), 0);
    Pose pose;
    pose.translation = Eigen::Vector3d(
        x + rng.NextSymmetric(0.15), rng.NextSymmetric(0.15), rng.NextSymmetric(0.1));
    const double dr = 4.0 * M_PI / 180.0;
    pose.rotation = Eigen::Quaterniond(PerturbPose(Pose::Identity(),
                                                   Eigen::Vector3d::Zero(),
                                                   rng.NextSymmetric(dr),
                                                   rng.NextSymmetric(dr),
                                                   rng.NextSymmetric(dr))
                                           .rotation);
    poses.push_back(pose);
  }
  return poses;
}

struct SideScores {
  std::vector<double> good;
  std::vector<double> degraded;
};

SideScores ScoreBothSides(const GaussianScene& scene) {
  const PreparedScene prepared(scene);
  ObservabilityOptions options;
  const ObservabilityScorer scorer(prepared, kCamera, Similarity{}, options);
  SideScores split;
  for (const auto& score : scorer.ScoreAll(CamerasFacing(-1.3, 12, 1)))
    split.good.push_back(score.f_gs);
  for (const auto& score : scorer.ScoreAll(CamerasFacing(+1.3, 12, 2))) {
    split.degraded.push_back(score.f_gs);
  }
  return split;
}

// Every degraded-side candidate ranks below every good-side one; the message
// gives the margin between the worst good and the best degraded score.
void ExpectDegradedRankLower(const SideScores& split, const char* what) {
  const double worst_good = *std::min_element(split.good.begin(), split.good.end());
  const double best_degraded = *std::max_element(split.degraded.begin(), split.degraded.end());
  EXPECT_GT(worst_good, 0.0) << what;
  EXPECT_LT(best_degraded, worst_good)
      << what << ": worst good f_gs " << worst_good << ", best degraded " << best_degraded;
  ::testing::Test::RecordProperty(std::string(what) + "_worst_good", std::to_string(worst_good));
  ::testing::Test::RecordProperty(std::string(what) + "_best_degraded",
                                  std::to_string(best_degraded));
}

TEST(Observability, BothHalvesIntactScoreAlike) {
  const SideScores split = ScoreBothSides(WallScene(nullptr));
  const double good = *std::min_element(split.good.begin(), split.good.end());
  const double other = *std::min_element(split.degraded.begin(), split.degraded.end());
  EXPECT_GT(good, 0.0);
  EXPECT_GT(other, 0.5 * good);  // the control: without damage the sides are comparable
}

TEST(Observability, HolesRankLower) {
  const SideScores split = ScoreBothSides(WallScene([](GaussianScene* scene) {
    // 3 cm holes over about 60% of the surface: the opacity gate closes.
    PunchHoles(RightHalf, 0.6, 0.03, 3, scene);
  }));
  ExpectDegradedRankLower(split, "holes");
}

TEST(Observability, FloatersRankLower) {
  const SideScores split = ScoreBothSides(WallScene([](GaussianScene* scene) {
    // Dust-like floaters 0.3-1.0 m from the cameras: the offset views disagree (SSIM falls).
    AddFloaters(Box3d{{0.4, -0.8, 0.3}, {2.2, 0.8, 1.0}}, 3000, 0.012, 5, scene);
  }));
  ExpectDegradedRankLower(split, "floaters");
}

TEST(Observability, BlurRankLower) {
  const SideScores split = ScoreBothSides(WallScene([](GaussianScene* scene) {
    // A strong blur (colours low-passed over 20 cm, about 20 px at the scoring
    // size): gradients and the stereo ratio vanish. A mild blur (8 cm) is not
    // reliably ranked lower: SSIM rises as the gradients fall.
    BlurGaussians(RightHalf, 4.0, 0.2, scene);
  }));
  ExpectDegradedRankLower(split, "blur");
}

TEST(Observability, LowOpacityRankLower) {
  const SideScores split = ScoreBothSides(WallScene([](GaussianScene* scene) {
    // Opacity scaled by 0.15: the accumulated opacity stays under the 0.5 gate.
    FadeOpacity(RightHalf, 0.15, scene);
  }));
  ExpectDegradedRankLower(split, "low_opacity");
}

TEST(Observability, EmptySpaceScoresNearZero) {
  const PreparedScene prepared(WallScene(nullptr));
  const ObservabilityScorer scorer(prepared, kCamera, Similarity{}, ObservabilityOptions{});
  Pose away;
  away.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()));
  const ObservabilityScore score = scorer.Score(away);
  EXPECT_LT(score.f_gs, 1e-6);
  const ObservabilityScore facing = scorer.Score(CamerasFacing(-1.0, 1, 1)[0]);
  EXPECT_GT(facing.f_gs, 1000 * std::max(score.f_gs, 1e-9));
}

TEST(Observability, SameScoresOnAnyThreadCount) {
  const PreparedScene prepared(
      WallScene([](GaussianScene* scene) { BlurGaussians(RightHalf, 3.0, 0.05, scene); }));
  auto poses = CamerasFacing(-1.0, 6, 4);
  const auto more = CamerasFacing(1.0, 6, 5);
  poses.insert(poses.end(), more.begin(), more.end());
  std::vector<std::vector<ObservabilityScore>> runs;
  for (int threads : {1, 2, 4}) {
    ObservabilityOptions options;
    options.threads = threads;
    const ObservabilityScorer scorer(prepared, kCamera, Similarity{}, options);
    runs.push_back(scorer.ScoreAll(poses));
  }
  for (size_t r = 1; r < runs.size(); ++r) {
    for (size_t i = 0; i < poses.size(); ++i) EXPECT_EQ(runs[r][i].f_gs, runs[0][i].f_gs) << i;
  }
  // Score() on its own agrees with ScoreAll().
  const ObservabilityScorer scorer(prepared, kCamera, Similarity{}, ObservabilityOptions{});
  ObservabilityViews views;
  EXPECT_EQ(scorer.Score(poses[3], &views).f_gs, runs[0][3].f_gs);
  EXPECT_EQ(views.center.rgb.width, 160);
  EXPECT_EQ(views.center.rgb.height, 120);
  EXPECT_EQ(views.maps.weight.width, 160);
}

TEST(Observability, OffsetViewsFollowTheConvention) {
  ObservabilityOptions options;
  Pose pose;
  pose.translation = Eigen::Vector3d(1, 2, 3);
  pose.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()));
  const Pose plus = OffsetView(pose, +1.0, options);
  // +2 cm along the camera's own x axis ...
  EXPECT_LT(
      (plus.translation - (pose.translation + pose.rotation * Eigen::Vector3d(0.02, 0, 0))).norm(),
      1e-12);
  // ... and +2 deg about its y axis (right-handed: z turns towards +x).
  const Eigen::Vector3d forward_in_cam =
      pose.rotation.conjugate() * (plus.rotation * Eigen::Vector3d::UnitZ());
  EXPECT_NEAR(forward_in_cam.x(), std::sin(2.0 * M_PI / 180), 1e-12);
  const Pose minus = OffsetView(pose, -1.0, options);
  EXPECT_LT(
      (minus.translation - (pose.translation - pose.rotation * Eigen::Vector3d(0.02, 0, 0))).norm(),
      1e-12);
  ObservabilityOptions bad;
  bad.scoring_width = 4;
  EXPECT_ANY_THROW(bad.Check());
}

// A splat that lives in its own frame and scale scores the same poses the same.
TEST(Observability, SplatFromWorldIsApplied) {
  const GaussianScene world_scene = WallScene(nullptr);
  Similarity splat_from_world;
  splat_from_world.scale = 2.0;
  splat_from_world.rotation_translation.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, 1, 0.2).normalized()));
  splat_from_world.rotation_translation.translation = Eigen::Vector3d(1, -2, 3);
  GaussianScene splat_scene = world_scene;
  for (size_t i = 0; i < splat_scene.size(); ++i) {
    const Eigen::Vector3d p(world_scene.positions[3 * i],
                            world_scene.positions[3 * i + 1],
                            world_scene.positions[3 * i + 2]);
    const Eigen::Vector3d q = splat_from_world * p;
    for (int a = 0; a < 3; ++a) {
      splat_scene.positions[3 * i + a] = static_cast<float>(q[a]);
      splat_scene.log_scales[3 * i + a] += static_cast<float>(std::log(2.0));
    }
    const Eigen::Quaterniond r(world_scene.rotations[4 * i],
                               world_scene.rotations[4 * i + 1],
                               world_scene.rotations[4 * i + 2],
                               world_scene.rotations[4 * i + 3]);
    const Eigen::Quaterniond turned = splat_from_world.rotation_translation.rotation * r;
    splat_scene.rotations[4 * i] = static_cast<float>(turned.w());
    splat_scene.rotations[4 * i + 1] = static_cast<float>(turned.x());
    splat_scene.rotations[4 * i + 2] = static_cast<float>(turned.y());
    splat_scene.rotations[4 * i + 3] = static_cast<float>(turned.z());
  }
  const PreparedScene a(world_scene);
  const PreparedScene b(splat_scene);
  ObservabilityOptions options;
  ObservabilityOptions scaled = options;
  const ObservabilityScorer plain(a, kCamera, Similarity{}, options);
  const ObservabilityScorer aligned(b, kCamera, splat_from_world, scaled);
  const Pose pose = CamerasFacing(-1.0, 1, 9)[0];
  // The near plane is in splat units, so the renders agree only up to float rounding.
  EXPECT_NEAR(aligned.Score(pose).f_gs, plain.Score(pose).f_gs, 0.02 * plain.Score(pose).f_gs);
}

// f_gs's bits as the project computed them before the per-term breakdown
// shared its code (scores.csv stays byte-equal). The project compiles as ISO
// C++ (no fused multiply-adds are contracted), so the bits hold on x86-64.
TEST(Observability, FGsBitsArePinned) {
  const PreparedScene prepared(
      WallScene([](GaussianScene* scene) { BlurGaussians(RightHalf, 3.0, 0.05, scene); }));
  const ObservabilityScorer scorer(prepared, kCamera, Similarity{}, ObservabilityOptions{});
  auto poses = CamerasFacing(-1.0, 2, 4);
  const auto more = CamerasFacing(1.0, 2, 5);
  poses.insert(poses.end(), more.begin(), more.end());
  const double pinned[4][3] = {{0x1.41d41d17368aep-5, 0x1.03959ab080e99p-1, 0x1.3d627b8a9d2ccp-4},
                               {0x1.4c44018905297p-5, 0x1.157fad2389de1p-1, 0x1.328620fae26c8p-4},
                               {0x1.d3a645ace1c57p-5, 0x1.82a9751fbc19p-1, 0x1.359eb8880d335p-4},
                               {0x1.9796a8c72e72cp-5, 0x1.834eeb032d466p-1, 0x1.0d6798bca946cp-4}};
  const std::vector<ObservabilityScore> scores = scorer.ScoreAll(poses);
  const std::vector<ObservabilityTerms> terms = scorer.TermsAll(poses);
  for (size_t i = 0; i < poses.size(); ++i) {
    EXPECT_EQ(scores[i].f_gs, pinned[i][0]) << i;
    EXPECT_EQ(scores[i].ssim, pinned[i][1]) << i;
    EXPECT_EQ(scores[i].weighted_mean, pinned[i][2]) << i;
    EXPECT_EQ(terms[i].f_gs, pinned[i][0]) << i;
  }
}

// The breakdown comes from the same renders and pixels as f_gs: equal bits,
// and terms that multiply back to it.
TEST(Observability, TermsShareTheComputationOfFGs) {
  const PreparedScene prepared(
      WallScene([](GaussianScene* scene) { PunchHoles(RightHalf, 0.6, 0.03, 3, scene); }));
  auto poses = CamerasFacing(-1.3, 3, 1);
  const auto more = CamerasFacing(1.3, 3, 2);
  poses.insert(poses.end(), more.begin(), more.end());
  ObservabilityOptions options;
  options.threads = 2;
  const ObservabilityScorer scorer(prepared, kCamera, Similarity{}, options);
  const std::vector<ObservabilityScore> scores = scorer.ScoreAll(poses);
  const std::vector<ObservabilityTerms> terms = scorer.TermsAll(poses);
  ASSERT_EQ(terms.size(), poses.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    const ObservabilityTerms& t = terms[i];
    EXPECT_EQ(t.f_gs, scores[i].f_gs) << i;
    EXPECT_EQ(t.ssim, scores[i].ssim) << i;
    EXPECT_EQ(t.means.weighted, scores[i].weighted_mean) << i;
    EXPECT_EQ(t.f_gs, t.ssim * t.means.weighted) << i;
    const ObservabilityTerms one = scorer.Terms(poses[i]);
    EXPECT_EQ(one.f_gs, t.f_gs) << i;
    EXPECT_EQ(one.means.weight, t.means.weight) << i;
    EXPECT_NEAR(t.means.gradient, 1.0, 1e-5) << i;  // g_hat's mean is 1 on a textured view
    for (double gate : {t.means.opacity_gate, t.means.luminance_gate, t.means.entropy_gate}) {
      EXPECT_GE(gate, t.means.weight) << i;  // w is their product, each in [0, 1]
      EXPECT_LE(gate, 1.0) << i;
    }
    EXPECT_GT(t.means.ratio, 0.0) << i;
    EXPECT_GT(t.means.raw_gradient, 0.0) << i;
  }
  // Holes close the opacity gate on the damaged side (poses 3..5) only.
  for (size_t i = 3; i < 6; ++i) {
    EXPECT_LT(terms[i].means.opacity_gate, terms[0].means.opacity_gate) << i;
  }
  // Looking at nothing: no opacity, nothing to score.
  Pose away;
  away.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()));
  const ObservabilityTerms empty = scorer.Terms(away);
  EXPECT_LT(empty.means.opacity_gate, 1e-2);
  EXPECT_EQ(empty.means.opacity, 0.0);
  EXPECT_EQ(empty.f_gs, scorer.Score(away).f_gs);
}

// A variant replaces f_gs by its own formula of the same terms; the paper's
// stays the default and its bits do not move.
TEST(Observability, VariantsScoreTheirFormula) {
  const PreparedScene prepared(
      WallScene([](GaussianScene* scene) { FadeOpacity(RightHalf, 0.15, scene); }));
  auto poses = CamerasFacing(-1.3, 2, 1);
  const auto more = CamerasFacing(1.3, 2, 2);
  poses.insert(poses.end(), more.begin(), more.end());
  ObservabilityOptions options;
  EXPECT_EQ(options.variant, ObservabilityVariant::kPaper);
  const ObservabilityScorer paper(prepared, kCamera, Similarity{}, options);
  const std::vector<ObservabilityTerms> terms = paper.TermsAll(poses);
  for (const std::string& name : ObservabilityVariantNames()) {
    options.variant = ParseObservabilityVariant(name);
    EXPECT_EQ(ObservabilityVariantName(options.variant), name);
    const ObservabilityScorer scorer(prepared, kCamera, Similarity{}, options);
    const std::vector<ObservabilityScore> scores = scorer.ScoreAll(poses);
    for (size_t i = 0; i < poses.size(); ++i) {
      const ObservabilityTerms& t = terms[i];
      EXPECT_EQ(scores[i].f_gs, VariantScore(options.variant, t.ssim, t.means)) << name;
      EXPECT_EQ(scores[i].ssim, t.ssim) << name;
      EXPECT_EQ(scorer.Terms(poses[i]).f_gs, scores[i].f_gs) << name;
    }
  }
  EXPECT_EQ(VariantScore(ObservabilityVariant::kPaper, terms[0].ssim, terms[0].means),
            terms[0].f_gs);
  EXPECT_EQ(VariantScore(ObservabilityVariant::kNoRatio, 0.5, ObservabilityMeans{.weight = 0.3}),
            0.5 * 0.3);
  EXPECT_EQ(
      VariantScore(ObservabilityVariant::kCoverage, 0.5, ObservabilityMeans{.opacity_gate = 0.8}),
      0.5 * 0.8);
  // The faded side closes the opacity gate: coverage ranks it lower too.
  options.variant = ObservabilityVariant::kCoverage;
  const ObservabilityScorer coverage(prepared, kCamera, Similarity{}, options);
  const std::vector<ObservabilityScore> scores = coverage.ScoreAll(poses);
  EXPECT_LT(std::max(scores[2].f_gs, scores[3].f_gs), std::min(scores[0].f_gs, scores[1].f_gs));
  EXPECT_THROW(ParseObservabilityVariant("papers", "--gs-variant"), InputError);
  try {
    ParseObservabilityVariant("papers", "--gs-variant");
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("--gs-variant"), std::string::npos);
  }
}

}  // namespace
}  // namespace posecompass
