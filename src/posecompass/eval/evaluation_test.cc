#include "posecompass/eval/evaluation.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

TEST(Evaluation, HandComputedErrorsAndRecalls) {
  std::vector<Frame> truth(4);
  PoseTable predictions;
  const double offsets_cm[] = {1.0, 4.0, 30.0, 600.0};
  const double angles_deg[] = {1.0, 4.0, 1.0, 1.0};
  for (size_t i = 0; i < 4; ++i) {
    truth[i].name = "f" + std::to_string(i);
    Pose predicted;
    predicted.translation = Eigen::Vector3d(offsets_cm[i] / 100.0, 0, 0);
    predicted.rotation = Eigen::AngleAxisd(angles_deg[i] * M_PI / 180, Eigen::Vector3d::UnitY());
    predictions.Add(truth[i].name, predicted);
  }
  // Rows are matched by name, not by position.
  std::swap(predictions.names[0], predictions.names[3]);
  std::swap(predictions.poses[0], predictions.poses[3]);
  predictions.Add("extra", Pose::Identity());
  const EvalSummary summary = EvaluatePredictions(truth, predictions);
  EXPECT_EQ(summary.count, 4u);
  EXPECT_EQ(summary.unused, 1u);
  EXPECT_NEAR(summary.median_translation_cm, 17.0, 1e-9);
  EXPECT_NEAR(summary.median_rotation_deg, 1.0, 1e-6);
  EXPECT_NEAR(summary.mean_translation_cm, (1 + 4 + 30 + 600) / 4.0, 1e-9);
  EXPECT_NEAR(summary.mean_rotation_deg, 7.0 / 4, 1e-6);
  // 2cm_2deg: f0; 5cm_5deg: f0 f1; 10cm_5deg: f0 f1; 25cm_2deg: f0; 50cm_5deg: f0..f2; 500cm_10deg:
  // f0..f2
  const std::vector<double> expected = {0.25, 0.5, 0.5, 0.25, 0.75, 0.75};
  ASSERT_EQ(summary.recall.size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) EXPECT_DOUBLE_EQ(summary.recall[i], expected[i]);
  const auto json = summary.ToJson();
  EXPECT_EQ(json["recall"]["50cm_5deg"], 0.75);
  EXPECT_EQ(json.begin().key(), "count");
}

TEST(Evaluation, RecallThresholdsAreStrict) {
  std::vector<Frame> truth(1);
  truth[0].name = "a";
  PoseTable predictions;
  Pose predicted;
  predicted.translation = Eigen::Vector3d(0.05, 0, 0);  // exactly 5 cm
  predictions.Add("a", predicted);
  const EvalSummary summary = EvaluatePredictions(truth, predictions);
  EXPECT_EQ(summary.recall[1], 0.0);  // 5cm_5deg needs < 5 cm
  EXPECT_EQ(summary.recall[2], 1.0);
}

TEST(Evaluation, MissingAndDuplicatePredictions) {
  std::vector<Frame> truth(2);
  truth[0].name = "a";
  truth[1].name = "b";
  PoseTable predictions;
  predictions.Add("a", Pose::Identity());
  EXPECT_THROW(EvaluatePredictions(truth, predictions), InputError);
  const EvalSummary summary = EvaluatePredictions(truth, predictions, {true, {}});
  EXPECT_EQ(summary.count, 1u);
  EXPECT_EQ(summary.missing, 1u);
  predictions.Add("a", Pose::Identity());
  EXPECT_THROW(EvaluatePredictions(truth, predictions, {true, {}}), InputError);
}

TEST(Evaluation, ShopFacadeTransPoseNet) {
  const fs::path root = fs::path(POSECOMPASS_SHARED_DATA) / "cambridge" / "ShopFacade";
  if (!fs::exists(root)) GTEST_SKIP() << "shared data absent: " << root;
  const Dataset test = ReadDataset(root, {DatasetFormat::kAuto, Split::kTest});
  const PoseTable predictions = ReadPoseTable(root / "predictions_test_transposenet.csv");
  const EvalSummary summary = EvaluatePredictions(test.frames, predictions);
  EXPECT_EQ(summary.count, 103u);
  EXPECT_NEAR(summary.median_translation_cm, 55.0, 3.0);
  EXPECT_NEAR(summary.median_rotation_deg, 3.4, 0.2);
}

// Ground truth in units of 0.5 m (centres x 2) with a stated scale gives the
// metric figures; an assumed scale reports scene units and fractions.
TEST(Evaluation, SceneUnitsConvertBackToMetres) {
  std::vector<Frame> truth(3);
  PoseTable metric;
  PoseTable units;
  const double offsets_cm[] = {1.0, 4.0, 30.0};
  for (size_t i = 0; i < 3; ++i) {
    truth[i].name = "f" + std::to_string(i);
    truth[i].world_from_cam.translation = Eigen::Vector3d(0.2 * i, 0, 0);
    Pose predicted = truth[i].world_from_cam;
    predicted.translation.y() += offsets_cm[i] / 100.0;
    metric.Add(truth[i].name, predicted);
    predicted.translation *= 2.0;
    units.Add(truth[i].name, predicted);
  }
  std::vector<Frame> truth_units = truth;
  for (Frame& frame : truth_units) frame.world_from_cam.translation *= 2.0;
  const EvalSummary expected = EvaluatePredictions(truth, metric);
  EvalOptions options;
  options.scale.metres_per_unit = 0.5;
  options.scale.source = ScaleSource::kStated;
  const EvalSummary stated = EvaluatePredictions(truth_units, units, options);
  EXPECT_NEAR(stated.median_translation_cm, expected.median_translation_cm, 1e-9);
  EXPECT_NEAR(stated.mean_translation_cm, expected.mean_translation_cm, 1e-9);
  EXPECT_EQ(stated.recall, expected.recall);  // the 2 cm / 5 cm thresholds at 0.5 m per unit
  EXPECT_NEAR(stated.median_translation_units, 0.08, 1e-12);
  auto json = stated.ToJson();
  EXPECT_EQ(json["metres_per_unit"], 0.5);
  json.erase("metres_per_unit");
  EXPECT_EQ(json.dump().size(), expected.ToJson().dump().size());  // the same fields otherwise
  EXPECT_FALSE(expected.ToJson().contains("units"));
  EXPECT_NE(stated.Report().find(" cm"), std::string::npos);

  options.scale.source = ScaleSource::kAssumed;
  options.scale.extent = 0.4;
  const EvalSummary assumed = EvaluatePredictions(truth_units, units, options);
  const auto scene = assumed.ToJson();
  EXPECT_EQ(scene["units"], "scene");
  EXPECT_NEAR(scene["median_translation_units"].get<double>(), 0.08, 1e-12);
  EXPECT_NEAR(scene["median_translation_fraction"].get<double>(), 0.2, 1e-12);
  EXPECT_EQ(scene["metres_per_unit_assumed"], 0.5);
  EXPECT_FALSE(scene.contains("median_translation_cm"));
  EXPECT_FALSE(scene.contains("recall"));
  EXPECT_EQ(scene["recall_at_assumed_scale"]["5cm_5deg"], expected.recall[1]);
  const std::string report = assumed.Report();
  EXPECT_EQ(report.find(" cm"), std::string::npos) << report;
  EXPECT_NE(report.find("0.08 units (20.00% of the scene extent)"), std::string::npos) << report;
}

}  // namespace
}  // namespace posecompass
