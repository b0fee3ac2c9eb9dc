#include "posecompass/pipeline/demo_scene.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <filesystem>
#include <limits>
#include <utility>

#include "posecompass/eval/coverage.h"
#include "posecompass/image/image_io.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/observability/observability.h"
#include "posecompass/pipeline/run_config.h"
#include "posecompass/ranking/candidate_scores.h"
#include "posecompass/ranking/score_table.h"
#include "posecompass/render/prepared_scene.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/synth/ray_cast.h"
#include "posecompass/synth/rooms.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

DemoSceneOptions SmallOptions() {
  DemoSceneOptions options;
  options.train_frames = 24;
  options.test_frames = 8;
  options.width = 64;
  options.height = 48;
  options.spacing = 0.12;
  return options;
}

TEST(DemoSceneTest, DeterministicInTheSeed) {
  const DemoScene a = BuildDemoScene(SmallOptions());
  const DemoScene b = BuildDemoScene(SmallOptions());
  EXPECT_EQ(EncodePly(a.ground_truth), EncodePly(b.ground_truth));
  EXPECT_GT(a.ground_truth.size(), 5000u);
  DemoSceneOptions other = SmallOptions();
  other.seed = 3;
  EXPECT_NE(EncodePly(BuildDemoScene(other).ground_truth), EncodePly(a.ground_truth));
}

TEST(DemoSceneTest, TestPathIsNearButNotOnTheTrainingPath) {
  for (const TestWalk walk : {TestWalk::kWalk, TestWalk::kNear}) {
    DemoSceneOptions options = SmallOptions();
    options.test_walk = walk;
    const DemoPaths demo = BuildDemoPaths(options);
    ASSERT_EQ(demo.train.size(), 24u);
    ASSERT_EQ(demo.test.size(), 8u);
    for (const Pose& test : demo.test) {
      double nearest = std::numeric_limits<double>::infinity();
      for (const Pose& train : demo.train) {
        nearest = std::min(nearest, (test.translation - train.translation).norm());
      }
      EXPECT_GT(nearest, 0.03) << TestWalkName(walk);
      EXPECT_LT(nearest, 0.8) << TestWalkName(walk);
    }
  }
}

// The walk's coverage lies in 7-Scenes' range (DESIGN §5) for the demo's
// seeds at its default and --quick sizes.
TEST(DemoSceneTest, TestWalkCoverageIsSevenScenesLike) {
  for (const auto& [train, test] : {std::pair{240, 60}, std::pair{120, 30}}) {
    for (uint64_t seed = 0; seed < 5; ++seed) {
      DemoSceneOptions options;
      options.train_frames = train;
      options.test_frames = test;
      options.seed = seed;
      const DemoPaths paths = BuildDemoPaths(options);
      const CoverageSummary coverage = TestToTrainCoverage(paths.test, paths.train);
      const std::string where =
          fmt::format("seed {}, {} / {}: {}", seed, train, test, coverage.Report());
      EXPECT_GE(coverage.distance_m.median, 0.20) << where;
      EXPECT_LE(coverage.distance_m.median, 0.30) << where;
      EXPECT_GE(coverage.rotation_deg.median, 12.0) << where;
    }
  }
}

// Every walk frame stays in the room, above its objects, and looks at the room
// from afar: the rays through the image centre and corners meet a surface no
// nearer than 1 m (the training path keeps the same).
TEST(DemoSceneTest, TestWalkStaysInsideAndSeesTheRoom) {
  DemoSceneOptions options;
  const DemoPaths paths = BuildDemoPaths(options);
  const SyntheticScene room = DemoRoom(options.seed);
  const double w = options.width, h = options.height, f = 0.8 * options.width;
  for (const std::vector<Pose>* poses : {&paths.train, &paths.test}) {
    for (const Pose& pose : *poses) {
      const Eigen::Vector3d& c = pose.translation;
      EXPECT_LT(c.head<2>().cwiseAbs().maxCoeff(), 2.0);
      EXPECT_GT(c.z(), 1.15);  // the tallest object (the cabinet) is 1.1 m high
      EXPECT_LT(c.z(), 1.8);
      for (const auto& [u, v] : {std::pair{0.5 * w, 0.5 * h},
                                 std::pair{0.0, 0.0},
                                 std::pair{w, 0.0},
                                 std::pair{0.0, h},
                                 std::pair{w, h}}) {
        const Eigen::Vector3d ray_in_cam((u - 0.5 * w) / f, (v - 0.5 * h) / f, 1.0);
        const RayHit hit = CastRay(room, c, (pose.rotation * ray_in_cam).normalized());
        ASSERT_TRUE(hit.hit());
        EXPECT_GT(hit.distance, 1.0);
      }
    }
  }
}

// --test-walk near reproduces the demo's earlier test poses (seed 0, 60
// frames; the figures printed by the code before the walk existed, to 1e-12 so
// that another CPU's last bits pass: on one machine they are bit for bit the same).
TEST(DemoSceneTest, NearWalkGivesTheEarlierPoses) {
  DemoSceneOptions options;
  options.test_walk = TestWalk::kNear;
  const DemoPaths paths = BuildDemoPaths(options);
  ASSERT_EQ(paths.test.size(), 60u);
  const auto expect_pose = [&](size_t i, const std::array<double, 7>& v) {
    const Pose& p = paths.test[i];
    const std::array<double, 7> got = {p.translation.x(),
                                       p.translation.y(),
                                       p.translation.z(),
                                       p.rotation.w(),
                                       p.rotation.x(),
                                       p.rotation.y(),
                                       p.rotation.z()};
    for (size_t k = 0; k < 7; ++k) EXPECT_NEAR(got[k], v[k], 1e-12) << i << " " << k;
  };
  expect_pose(0,
              {-0.68247860641940894,
               -0.032904972177543547,
               1.3733146864499914,
               -0.01899736224559459,
               -0.02391550459870536,
               0.81051106329474176,
               -0.58492646131315185});
  expect_pose(7,
              {-0.051959752520578349,
               -0.64034018458220654,
               1.3122949178274672,
               -0.14833370376454735,
               0.16698742288403792,
               -0.68258870987760878,
               0.69583400755759328});
  expect_pose(59,
              {-0.62524669138419309,
               0.056730268804985849,
               1.3970516480566024,
               -0.12967088522034506,
               0.15663710874203776,
               0.78211696770863637,
               -0.58901895259266068});
  double sum = 0.0;
  for (const Pose& p : paths.test) sum += p.translation.sum() + p.rotation.coeffs().sum();
  EXPECT_NEAR(sum, 84.9521820682917, 1e-9);
  EXPECT_EQ(ParseTestWalk("near", "--test-walk"), TestWalk::kNear);
  EXPECT_EQ(ParseTestWalk("walk", "--test-walk"), TestWalk::kWalk);
  EXPECT_THROW(ParseTestWalk("shifted", "--test-walk"), InputError);
}

TEST(DemoSceneTest, WritesASevenScenesDatasetAndAConfigThatReconstructs) {
  const TempFolder folder("demo_scene");
  const DemoSceneOptions options = SmallOptions();
  const DemoSceneFiles files = WriteDemoScene(folder.path(), BuildDemoScene(options), options);
  const Dataset train = ReadDataset(files.dataset);
  DatasetOptions test_split;
  test_split.split = Split::kTest;
  EXPECT_EQ(train.frames.size(), 24u);
  EXPECT_EQ(ReadDataset(files.dataset, test_split).frames.size(), 8u);
  const Image frame = ReadPng(files.dataset / train.frames[0].name);
  EXPECT_EQ(frame.width, 64);
  EXPECT_GT(ReadScene(files.ground_truth).size(), 0u);
  EXPECT_EQ(ReadCamera(files.camera).width, 64);
  EXPECT_EQ(ReadPoseTable(files.train_predictions).names[3], train.frames[3].name);
  const RunConfig config = DemoRunConfig(files, folder / "work", 5);
  EXPECT_EQ(config.select.k, 5);
  EXPECT_TRUE(config.reconstruct.enabled);
  EXPECT_TRUE(config.splat.empty());
  EXPECT_NO_THROW(config.WithReconstruction().Check());
}

// The check's table on a tiny room: a "reconstruction" that is the ground
// truth with every third Gaussian faded, scored by f_gs as the score stage does.
TEST(DemoSceneTest, ReconstructionCheckReportsEveryTermOfFGs) {
  const TempFolder folder("demo_check");
  const DemoScene demo = BuildDemoScene(SmallOptions());
  GaussianScene faded = demo.ground_truth;
  for (size_t i = 0; i < faded.size(); i += 3) faded.opacity_logits[i] -= 4.0f;
  const fs::path work = folder / "work";
  CreateDirectories(work);
  WritePly(work / kReconstructionFile, faded);
  ObservabilityOptions observability;
  observability.scoring_width = 32;
  observability.threads = 1;
  ScoreTable table;
  for (size_t i = 0; i < 12; ++i) {
    table.names.push_back("cand-" + std::to_string(i) + "-0");
    table.poses.push_back(demo.train[2 * i]);
    table.sources.push_back("seq-01/frame-" + std::to_string(2 * i));
  }
  for (int c = 0; c < kCriteria; ++c) table.raw[c].assign(table.size(), std::nullopt);
  const PreparedScene prepared(faded);
  const ObservabilityScorer scorer(prepared, demo.camera, Similarity{}, observability);
  std::vector<double> f_gs;
  for (const ObservabilityScore& score : scorer.ScoreAll(table.poses)) f_gs.push_back(score.f_gs);
  SetObservabilityScores(f_gs, &table);
  WriteScoreTable(work / "scores.csv", table);

  const ReconstructionCheckResult check = ReconstructionCheck(
      work, demo.ground_truth, {demo.test[0]}, demo.camera, observability, 8, 1);
  const auto& json = check.json;
  EXPECT_EQ(json["candidates"].get<size_t>(), 8u);
  EXPECT_TRUE(json["terms_match_scores"].get<bool>());
  ASSERT_EQ(check.rows.size(), 8u);
  EXPECT_EQ(check.rows[1].name, "cand-1-0");  // evenly spaced: rows 0, 1, 3, 4, 6, 7, 9, 10
  EXPECT_EQ(check.rows[2].name, "cand-3-0");
  const auto& terms = ObservabilityTermTable();
  ASSERT_EQ(json["terms"].size(), terms.size());
  for (size_t t = 0; t < terms.size(); ++t) {
    const auto& entry = json["terms"][t];
    EXPECT_EQ(entry["term"].get<std::string>(), terms[t].name);
    for (const char* key : {"spearman_psnr", "spearman_ssim"}) {
      EXPECT_GE(entry[key].get<double>(), -1.0) << terms[t].name;
      EXPECT_LE(entry[key].get<double>(), 1.0) << terms[t].name;
    }
    EXPECT_EQ(check.rows[0].terms.size(), terms.size());
  }
  // The f_gs row is f_gs of scores.csv against the same PSNR.
  EXPECT_EQ(json["terms"][0]["term"].get<std::string>(), "f_gs");
  EXPECT_DOUBLE_EQ(json["terms"][0]["spearman_psnr"].get<double>(),
                   json["spearman_f_gs_psnr"].get<double>());
  for (const ReconstructionCheckRow& row : check.rows) {
    EXPECT_GT(row.psnr, 5.0);
    EXPECT_GT(row.ssim, 0.0);
    EXPECT_LE(row.ssim, 1.0);
  }
  EXPECT_EQ(json["variant"].get<std::string>(), "paper");
  ASSERT_EQ(json["variants"].size(), ObservabilityVariantNames().size());
  EXPECT_EQ(json["variants"][0]["variant"].get<std::string>(), "paper");
  EXPECT_DOUBLE_EQ(json["variants"][0]["spearman_psnr"].get<double>(),
                   json["spearman_f_gs_psnr"].get<double>());
  const std::string csv = ReconstructionCheckCsv(check);
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "name,psnr,ssim,f_gs,s,mean_w_g_hat_r,mean_w,mean_sig_a,mean_sig_b,mean_sig_h,"
            "mean_g_hat,mean_r,mean_g_hat_r,mean_grad,mean_a,mean_b,mean_h");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 9);
}

}  // namespace
}  // namespace posecompass
