// Scene units through the CLI (DESIGN §3 "Units"): a COLMAP model in units
// of 0.5 m given --metres-per-unit 0.5 draws, scores and evaluates exactly
// what the metric pose CSV of the same scene does, up to the scale; without
// the flag the scale is assumed, with one warning and scene-unit figures; a
// bad value is one error line naming the flag.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "posecompass/cli/cli_test_fixture.h"
#include "posecompass/geometry/scene_scale.h"
#include "posecompass/io/colmap_test_util.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/ranking/score_table.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/synth/gaussian_patches.h"
#include "posecompass/util/files.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

constexpr double kMetresPerUnit = 0.5;  // the COLMAP model's scale

// images.txt of poses (world_from_cam, scene units).
std::string ImagesText(const PoseTable& poses) {
  std::vector<testing::ColmapImageRecord> images;
  for (size_t i = 0; i < poses.size(); ++i) {
    images.push_back(
        testing::ColmapImageAt(static_cast<std::uint32_t>(i + 1), poses.poses[i], poses.names[i]));
  }
  return testing::ColmapImagesText(images);
}

// The poses with every centre multiplied by `factor`.
PoseTable Scaled(const std::vector<Frame>& frames, double factor) {
  PoseTable table;
  for (const Frame& frame : frames) {
    Pose pose = frame.world_from_cam;
    pose.translation *= factor;
    table.Add(frame.name, pose);
  }
  return table;
}

class SceneUnitsTest : public CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    // 24 frames in front of a textured wall at z = 2 m: in the COLMAP model
    // (units of 0.5 m) the wall is at 4 units.
    PoseTable units;
    for (int i = 0; i < 24; ++i) {
      Pose pose;
      pose.translation = Eigen::Vector3d(-1.6 + 0.14 * i, 0.1 * (i % 3), 0.05 * (i % 4));
      pose.rotation = Eigen::AngleAxisd(0.02 * (i % 5), Eigen::Vector3d::UnitY());
      units.Add(fmt::format("f{:02d}.png", i), pose);
    }
    fs::create_directories(dir_ / "colmap");
    WriteFileAtomic(dir_ / "colmap" / "images.txt", ImagesText(units));
    WriteFileAtomic(dir_ / "colmap" / "cameras.txt", "1 PINHOLE 320 240 300 300 160 120\n");
    // The same frames in metres, as read back (the reader's doubles).
    DatasetOptions options;
    const Dataset train = ReadDataset(dir_ / "colmap", options);
    options.split = Split::kTest;
    const Dataset test = ReadDataset(dir_ / "colmap", options);
    ASSERT_EQ(train.frames.size(), 21u);  // every 8th frame is test
    ASSERT_EQ(test.frames.size(), 3u);
    WritePoseTable(Path("train_m.csv"), Scaled(train.frames, kMetresPerUnit));
    WritePoseTable(Path("test_m.csv"), Scaled(test.frames, kMetresPerUnit));
    // Predictions of the test frames: 3 cm and 1 deg off (in units: 6 cm / 0.5).
    PoseTable predicted_units;
    for (const Frame& frame : test.frames) {
      Pose pose = frame.world_from_cam;
      pose.translation.x() += 0.06;
      pose.rotation = pose.rotation * Eigen::AngleAxisd(M_PI / 180, Eigen::Vector3d::UnitX());
      predicted_units.Add(frame.name, pose);
    }
    WritePoseTable(Path("pred_units.csv"), predicted_units);
    PoseTable predicted_metres = predicted_units;
    for (Pose& pose : predicted_metres.poses) pose.translation *= kMetresPerUnit;
    WritePoseTable(Path("pred_m.csv"), predicted_metres);
  }

  std::vector<std::string> Candidates(const std::string& train, const std::string& out) const {
    return {"candidates", "--train", train, "--per-pose", "6", "--seed", "2", "--out", Path(out)};
  }
};

TEST_F(SceneUnitsTest, AStatedScaleDrawsThePoolOfTheMetricScene) {
  std::vector<std::string> colmap = Candidates(Path("colmap"), "cand_units.csv");
  colmap.insert(colmap.end(), {"--metres-per-unit", "0.5"});
  ASSERT_EQ(Run(colmap), 0) << stderr_;
  EXPECT_EQ(stderr_, "");  // a stated scale: no warning
  ASSERT_EQ(Run(Candidates(Path("train_m.csv"), "cand_m.csv")), 0) << stderr_;
  const PoseTable units = ReadPoseTable(Path("cand_units.csv"));
  const PoseTable metres = ReadPoseTable(Path("cand_m.csv"));
  ASSERT_EQ(units.size(), metres.size());
  ASSERT_EQ(units.size(), 21u * 6u);
  // dt 0.2 m = 0.4 units, the margin the same: the pool is the metric one x 2.
  for (size_t i = 0; i < units.size(); ++i) {
    EXPECT_EQ(units.names[i], metres.names[i]);
    EXPECT_EQ(units.extras[i], metres.extras[i]);
    EXPECT_LT((units.poses[i].translation * kMetresPerUnit - metres.poses[i].translation).norm(),
              1e-12)
        << units.names[i];
    EXPECT_LT(units.poses[i].rotation.angularDistance(metres.poses[i].rotation), 1e-12);
  }
}

TEST_F(SceneUnitsTest, AStatedScaleScoresLikeTheMetricScene) {
  // The wall, 2 m ahead of the metric cameras; the COLMAP cameras see it
  // through splat_from_world = 0.5 x (the splat is in metres).
  GaussianScene scene;
  TexturedPatch wall;
  wall.origin = Eigen::Vector3d(-3.0, -1.5, 2.0);
  wall.width = 6.0;
  wall.height = 3.0;
  wall.texture = NoiseTexture(Eigen::Vector3f(0.8f, 0.7f, 0.6f), 0.3, 1);
  SplatOptions splat;
  splat.spacing = 0.03;
  AddPatchGaussians(wall, splat, &scene);
  WritePly(dir_ / "wall.ply", scene);
  WriteFileAtomic(dir_ / "half.txt", "0.5 0 0 0\n0 0.5 0 0\n0 0 0.5 0\n0 0 0 1\n");
  std::vector<std::string> colmap = Candidates(Path("colmap"), "cand_units.csv");
  colmap.insert(colmap.end(), {"--metres-per-unit", "0.5"});
  ASSERT_EQ(Run(colmap), 0) << stderr_;
  ASSERT_EQ(Run(Candidates(Path("train_m.csv"), "cand_m.csv")), 0) << stderr_;
  const auto score = [&](const std::string& train, const std::string& candidates) {
    return std::vector<std::string>{"score",
                                    "--train",
                                    train,
                                    "--candidates",
                                    Path(candidates),
                                    "--splat",
                                    Path("wall.ply"),
                                    "--camera",
                                    Path("colmap"),
                                    "--scoring-width",
                                    "64",
                                    "--threads",
                                    "1"};
  };
  std::vector<std::string> units = score(Path("colmap"), "cand_units.csv");
  units.insert(units.end(), {"--metres-per-unit", "0.5", "--splat-from-world", Path("half.txt")});
  units.insert(units.end(), {"--out", Path("scores_units.csv")});
  ASSERT_EQ(Run(units), 0) << stderr_;
  std::vector<std::string> metres = score(Path("train_m.csv"), "cand_m.csv");
  metres.insert(metres.end(), {"--out", Path("scores_m.csv")});
  ASSERT_EQ(Run(metres), 0) << stderr_;
  const ScoreTable a = ReadScoreTable(Path("scores_units.csv"));
  const ScoreTable b = ReadScoreTable(Path("scores_m.csv"));
  ASSERT_EQ(a.size(), b.size());
  size_t observed = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    // f_nov is scale free (sigma_t); f_gs sees the same renders of the same
    // 2 cm offset (4 cm = 0.04 units x 0.5 in the splat).
    EXPECT_NEAR(*a.raw[kNovelty][i], *b.raw[kNovelty][i], 1e-9);
    EXPECT_NEAR(*a.raw[kObservability][i], *b.raw[kObservability][i], 1e-5) << a.names[i];
    if (*b.raw[kObservability][i] > 0) ++observed;
    EXPECT_NEAR(a.value[i], b.value[i], 1e-5);
  }
  EXPECT_GT(observed, a.size() / 2);  // the wall is in view
}

TEST_F(SceneUnitsTest, AStatedScaleEvaluatesInMetres) {
  ASSERT_EQ(Run({"eval",
                 "--gt",
                 Path("colmap"),
                 "--predictions",
                 Path("pred_units.csv"),
                 "--metres-per-unit",
                 "0.5",
                 "--json",
                 Path("eval_units.json")}),
            0)
      << stderr_;
  ASSERT_EQ(Run({"eval",
                 "--gt",
                 Path("test_m.csv"),
                 "--predictions",
                 Path("pred_m.csv"),
                 "--train",
                 Path("train_m.csv"),
                 "--json",
                 Path("eval_m.json")}),
            0)
      << stderr_;
  const auto units = nlohmann::json::parse(ReadTextFile(Path("eval_units.json")));
  const auto metres = nlohmann::json::parse(ReadTextFile(Path("eval_m.json")));
  EXPECT_NEAR(units["median_translation_cm"].get<double>(), 3.0, 1e-9);
  EXPECT_EQ(units["metres_per_unit"], 0.5);
  EXPECT_FALSE(metres.contains("metres_per_unit"));
  for (const char* key : {"median_translation_cm",
                          "mean_translation_cm",
                          "median_rotation_deg",
                          "mean_rotation_deg"}) {
    EXPECT_NEAR(units[key].get<double>(), metres[key].get<double>(), 1e-9) << key;
  }
  EXPECT_EQ(units["recall"], metres["recall"]);
  EXPECT_EQ(units["recall"]["5cm_5deg"], 1.0);
  EXPECT_EQ(units["recall"]["2cm_2deg"], 0.0);
  // The coverage in metres: 0.3 m per radian is 0.6 units per radian.
  for (const char* key : {"d_m", "centre_cm", "rotation_deg"}) {
    EXPECT_NEAR(units["coverage"][key]["median"].get<double>(),
                metres["coverage"][key]["median"].get<double>(),
                1e-9)
        << key;
  }
  EXPECT_EQ(units["error_by_coverage"], metres["error_by_coverage"]);
}

// Every key of a JSON tree.
void Keys(const nlohmann::json& json, std::vector<std::string>* keys) {
  if (json.is_object()) {
    for (const auto& [key, value] : json.items()) {
      keys->push_back(key);
      Keys(value, keys);
    }
  } else if (json.is_array()) {
    for (const auto& value : json) Keys(value, keys);
  }
}

TEST_F(SceneUnitsTest, AnUnstatedScaleIsAssumedWarnedAndReportedInSceneUnits) {
  // The pool: dt and the margin are the indoor preset's metres over the
  // assumed metres per unit.
  ASSERT_EQ(Run(Candidates(Path("colmap"), "cand_units.csv")), 0) << stderr_;
  EXPECT_EQ(std::count(stderr_.begin(), stderr_.end(), '\n'), 1) << stderr_;
  EXPECT_NE(stderr_.find("scale is unknown"), std::string::npos) << stderr_;
  EXPECT_NE(stderr_.find("--metres-per-unit"), std::string::npos) << stderr_;
  const Dataset train = ReadDataset(dir_ / "colmap");
  const double assumed = kIndoorTypicalExtentM / TrajectoryExtent(train.Poses());
  const PoseTable pool = ReadPoseTable(Path("cand_units.csv"));
  const double dt = 0.2 / assumed;
  for (size_t i = 0; i < pool.size(); ++i) {
    const Eigen::Vector3d moved =
        pool.poses[i].translation - train.frames[i / 6].world_from_cam.translation;
    EXPECT_LE(moved.cwiseAbs().maxCoeff(), dt + 1e-12);
  }
  ASSERT_EQ(Run({"eval",
                 "--gt",
                 Path("colmap"),
                 "--predictions",
                 Path("pred_units.csv"),
                 "--json",
                 Path("eval.json")}),
            0)
      << stderr_;
  EXPECT_NE(stderr_.find("--metres-per-unit"), std::string::npos) << stderr_;
  const auto json = nlohmann::json::parse(ReadTextFile(Path("eval.json")));
  EXPECT_EQ(json["units"], "scene");
  EXPECT_NEAR(json["median_translation_units"].get<double>(), 0.06, 1e-12);
  EXPECT_NEAR(json["metres_per_unit_assumed"].get<double>(), assumed, 1e-12);
  EXPECT_NEAR(json["median_translation_fraction"].get<double>(),
              0.06 / TrajectoryExtent(train.Poses()),
              1e-12);
  EXPECT_EQ(json["coverage"]["units"], "scene");
  EXPECT_NEAR(json["coverage"]["units_per_radian"].get<double>(), 0.3 / assumed, 1e-12);
  // No field names centimetres or metres: nothing holds scene units under them.
  std::vector<std::string> keys;
  Keys(json, &keys);
  for (const std::string& key : keys) {
    EXPECT_EQ(key.find("_cm"), std::string::npos) << key;
    EXPECT_NE(key.substr(key.size() > 2 ? key.size() - 2 : 0), "_m") << key;
  }
  // A stated scale of 1 on the same model: metres and cm again.
  ASSERT_EQ(Run({"eval",
                 "--gt",
                 Path("colmap"),
                 "--predictions",
                 Path("pred_units.csv"),
                 "--metres-per-unit",
                 "1",
                 "--json",
                 Path("eval.json")}),
            0)
      << stderr_;
  EXPECT_NEAR(
      nlohmann::json::parse(ReadTextFile(Path("eval.json")))["median_translation_cm"].get<double>(),
      6.0,
      1e-9);
}

TEST_F(SceneUnitsTest, BadScalesAreOneLineNamingTheFlag) {
  for (const char* bad : {"0", "-1", "nan", "inf"}) {
    std::vector<std::string> args = Candidates(Path("colmap"), "bad.csv");
    args.insert(args.end(), {"--metres-per-unit", bad});
    ExpectError(args, "--metres-per-unit");
    ExpectError({"eval",
                 "--gt",
                 Path("colmap"),
                 "--predictions",
                 Path("pred_units.csv"),
                 "--metres-per-unit",
                 bad},
                "--metres-per-unit");
    EXPECT_FALSE(fs::exists(dir_ / "bad.csv"));
  }
}

}  // namespace
}  // namespace posecompass
