#include "posecompass/ranking/ranking.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "posecompass/ranking/pose_index.h"
#include "posecompass/synth/trajectory.h"
#include "posecompass/util/error.h"
#include "posecompass/util/statistics.h"

namespace posecompass {
namespace {

TEST(Quantile, AverageRanksForTies) {
  const auto q = QuantileNormalize({3.0, 1.0, 3.0, 2.0, 5.0}, "x");
  // Sorted: 1 (rank 0), 2 (1), 3, 3 (2 and 3 -> 2.5), 5 (4); n - 1 = 4.
  EXPECT_DOUBLE_EQ(q[0], 2.5 / 4);
  EXPECT_DOUBLE_EQ(q[1], 0.0);
  EXPECT_DOUBLE_EQ(q[2], 2.5 / 4);
  EXPECT_DOUBLE_EQ(q[3], 1.0 / 4);
  EXPECT_DOUBLE_EQ(q[4], 1.0);
  EXPECT_EQ(QuantileNormalize({7.0}, "x"), std::vector<double>{1.0});
  EXPECT_EQ(QuantileNormalize({2.0, 2.0}, "x"), (std::vector<double>{0.5, 0.5}));
  EXPECT_THROW(QuantileNormalize({1.0, std::nan("")}, "f_diff"), InputError);
}

// f_diff and f_nov against a direct computation from their definitions.
TEST(PoseScores, MatchDefinitions) {
  TrajectoryOptions options;
  options.frames = 400;
  const auto training = GenerateHandheldTrajectory(options);
  const auto predicted = SimulatePredictions(training, 0.02, 0.4, 10.0, 5);
  std::vector<std::optional<Pose>> predictions(predicted.begin(), predicted.end());
  options.seed = 8;
  options.frames = 100;
  const auto candidates = GenerateHandheldTrajectory(options);
  PoseScoreOptions score_options;
  score_options.knn = 16;
  const PoseScores scores = ComputePoseScores(training, predictions, candidates, score_options);
  const double sigma_t = ComputeSigmaT(training);
  EXPECT_DOUBLE_EQ(scores.summary.sigma_t, sigma_t);
  // h: the median over training poses of the distance to the 16th nearest other.
  std::vector<double> kth;
  for (size_t j = 0; j < training.size(); ++j) {
    kth.push_back(
        BruteForceNearest(training, training[j], 16, sigma_t, 1.0, static_cast<std::ptrdiff_t>(j))
            .back()
            .distance);
  }
  const double h = Median(kth);
  EXPECT_DOUBLE_EQ(scores.summary.bandwidth, h);
  for (size_t c = 0; c < candidates.size(); ++c) {
    const auto neighbors = BruteForceNearest(training, candidates[c], 16, sigma_t, 1.0);
    double weighted = 0.0;
    double total = 0.0;
    for (const Neighbor& n : neighbors) {
      const double w = std::exp(-n.distance * n.distance / (2 * h * h));
      weighted += w * HybridDistance(predicted[n.index], training[n.index], sigma_t, 1.0);
      total += w;
    }
    EXPECT_NEAR(scores.f_diff[c], weighted / total, 1e-9 * (1 + weighted / total));
    EXPECT_DOUBLE_EQ(scores.f_nov[c], neighbors.front().distance);
  }
}

TEST(PoseScores, DifficultyFollowsTheErrors) {
  // Training poses on a line; the predictions are bad only for x > 5.
  std::vector<Pose> training(101);
  std::vector<std::optional<Pose>> predictions(training.size());
  for (size_t i = 0; i < training.size(); ++i) {
    training[i].translation = Eigen::Vector3d(0.1 * i, 0, 0);
    Pose prediction = training[i];
    if (i > 50) prediction.translation.y() += 1.0;
    predictions[i] = prediction;
  }
  std::vector<Pose> candidates(2);
  candidates[0].translation = Eigen::Vector3d(1.0, 0.05, 0);
  candidates[1].translation = Eigen::Vector3d(9.0, 0.05, 0);
  PoseScoreOptions options;
  options.knn = 8;
  const auto scores = ComputePoseScores(training, predictions, candidates, options);
  EXPECT_NEAR(scores.f_diff[0], 0.0, 1e-12);
  EXPECT_NEAR(scores.f_diff[1], 1.0 / scores.summary.sigma_t, 1e-9);
  EXPECT_NEAR(scores.f_nov[0], 0.05 / scores.summary.sigma_t, 1e-12);
}

// Errors given directly score exactly as the predictions they come from.
TEST(PoseScores, ErrorsGivenDirectlyMatchPredictions) {
  TrajectoryOptions options;
  options.frames = 200;
  const auto training = GenerateHandheldTrajectory(options);
  const auto predicted = SimulatePredictions(training, 0.02, 0.4, 10.0, 5);
  std::vector<std::optional<Pose>> predictions(predicted.begin(), predicted.end());
  options.seed = 8;
  options.frames = 50;
  const auto candidates = GenerateHandheldTrajectory(options);
  PoseScoreOptions score_options;
  score_options.knn = 8;
  const auto errors = PredictionErrors(training, predictions, score_options.lambda);
  const double sigma_t = ComputeSigmaT(training);
  ASSERT_EQ(errors.size(), training.size());
  EXPECT_EQ(*errors[3], HybridDistance(predicted[3], training[3], sigma_t, 1.0));
  const PoseScores from_poses = ComputePoseScores(training, predictions, candidates, score_options);
  const PoseScores from_errors =
      ComputePoseScoresFromErrors(training, errors, candidates, score_options);
  EXPECT_EQ(from_errors.f_diff, from_poses.f_diff);
  EXPECT_EQ(from_errors.f_nov, from_poses.f_nov);
  EXPECT_EQ(from_errors.summary.bandwidth, from_poses.summary.bandwidth);

  auto bad = errors;
  bad[7] = std::nan("");
  try {
    ComputePoseScoresFromErrors(training, bad, candidates, score_options);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "difficulty: error 7 is nan (expected a finite number >= 0)");
  }
  bad[7] = -1.0;
  EXPECT_THROW(ComputePoseScoresFromErrors(training, bad, candidates, score_options), InputError);
  bad.pop_back();
  try {
    ComputePoseScoresFromErrors(training, bad, candidates, score_options);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "difficulty: 199 errors for 200 training poses");
  }
}

TEST(PoseScores, BadInputs) {
  std::vector<Pose> training(3);
  for (size_t i = 0; i < 3; ++i) training[i].translation.x() = static_cast<double>(i);
  std::vector<std::optional<Pose>> predictions = {training[0], std::nullopt, training[2]};
  const std::vector<Pose> candidates = {Pose::Identity()};
  PoseScoreOptions options;
  EXPECT_THROW(ComputePoseScores(training, predictions, candidates, options), InputError);
  options.allow_missing_predictions = true;
  const auto scores = ComputePoseScores(training, predictions, candidates, options);
  EXPECT_EQ(scores.summary.with_predictions, 2u);
  EXPECT_EQ(scores.f_diff[0], 0.0);
  options.knn = 0;
  EXPECT_THROW(ComputePoseScores(training, {}, candidates, options), InputError);
  options.knn = 32;
  options.diff_bandwidth = 0.0;
  EXPECT_THROW(ComputePoseScores(training, predictions, candidates, options), InputError);
  // All centres equal: sigma_t = 0.
  std::vector<Pose> same(3);
  EXPECT_THROW(ComputePoseScores(same, {}, candidates, PoseScoreOptions{}), InputError);
  // Coinciding poses with identical predictions give h = 0: an error suggesting the flag.
  std::vector<Pose> pairs = {training[0], training[0], training[1], training[1]};
  std::vector<std::optional<Pose>> exact(pairs.begin(), pairs.end());
  PoseScoreOptions one;
  one.knn = 1;
  try {
    ComputePoseScores(pairs, exact, candidates, one);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--diff-bandwidth"), std::string::npos);
  }
}

TEST(Value, CombinesAndSwitchesOff) {
  ValueOptions options;
  EXPECT_DOUBLE_EQ(CombineValue(0.5, 0.5, 0.5, options), std::pow(0.5, 1.5) * 1.5 * 0.25);
  EXPECT_DOUBLE_EQ(CombineValue(0.5, std::nullopt, std::nullopt, options), std::pow(0.5, 1.5));
  options.use_diff = false;
  EXPECT_DOUBLE_EQ(CombineValue(0.5, 1.0, std::nullopt, options), 2.0);
}

TEST(Select, TopKCappedPerGroupSkipsFullGroupsInValueOrder) {
  const std::vector<double> values = {0.1, 0.9, 0.5, 0.8, 0.2, 0.7};
  const std::vector<std::string> groups = {"a", "a", "a", "b", "b", "c"};
  // Value order 1 (a), 3 (b), 5 (c), 2 (a), 4 (b), 0 (a); at most one per group.
  EXPECT_EQ(SelectTopKCapped(values, groups, 4, 1), (std::vector<size_t>{1, 3, 5}));
  EXPECT_EQ(SelectTopKCapped(values, groups, 4, 2), (std::vector<size_t>{1, 3, 5, 2}));
  // A cap no group reaches is SelectTopK.
  EXPECT_EQ(SelectTopKCapped(values, groups, 6, 10), SelectTopK(values, 6));
  EXPECT_THROW(SelectTopKCapped(values, {"a"}, 1, 1), InputError);
}

TEST(Select, TopKWithTiesAndRandom) {
  const std::vector<double> values = {0.1, 0.9, 0.5, 0.9, 0.2};
  EXPECT_EQ(SelectTopK(values, 3), (std::vector<size_t>{1, 3, 2}));
  const auto random = SelectRandom(100, 10, 7);
  EXPECT_EQ(random.size(), 10u);
  EXPECT_EQ(std::set<size_t>(random.begin(), random.end()).size(), 10u);
  EXPECT_EQ(random, SelectRandom(100, 10, 7));
  EXPECT_NE(random, SelectRandom(100, 10, 8));
  // Uniform: over many seeds every index is picked about equally often.
  std::vector<int> counts(20, 0);
  for (uint64_t seed = 0; seed < 2000; ++seed) {
    for (size_t i : SelectRandom(20, 5, seed)) ++counts[i];
  }
  for (int count : counts) EXPECT_NEAR(count, 500, 90);
}

}  // namespace
}  // namespace posecompass
