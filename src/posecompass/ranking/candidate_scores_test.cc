#include "posecompass/ranking/candidate_scores.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

Pose At(double x, double y) {
  Pose pose;
  pose.translation = Eigen::Vector3d(x, y, 0.0);
  return pose;
}

std::string ErrorOf(const std::function<void()>& run) {
  try {
    run();
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(MatchPredictions, MatchesByNameInTheFramesOrder) {
  PoseTable predictions;
  predictions.Add("b", At(2, 0));
  predictions.Add("a", At(1, 0));
  predictions.Add("other", At(9, 9));
  const auto matched = MatchPredictions({"a", "b"}, predictions, "pred.csv", false);
  ASSERT_EQ(matched.size(), 2u);
  EXPECT_DOUBLE_EQ(matched[0]->translation.x(), 1.0);
  EXPECT_DOUBLE_EQ(matched[1]->translation.x(), 2.0);
}

TEST(MatchPredictions, AMissingPredictionIsOneErrorUnlessAllowed) {
  PoseTable predictions;
  predictions.Add("a", At(1, 0));
  predictions.Add("c", At(3, 0));
  EXPECT_EQ(ErrorOf([&] {
              MatchPredictions({"a", "b", "c"}, predictions, "pred.csv", false);
            }),
            "pred.csv: no prediction for training frame 'b' (1 of 3 missing; pass "
            "--allow-missing-predictions to skip them)");
  const auto matched = MatchPredictions({"a", "b", "c"}, predictions, "pred.csv", true);
  EXPECT_TRUE(matched[0].has_value());
  EXPECT_FALSE(matched[1].has_value());
  EXPECT_TRUE(matched[2].has_value());
  // No name at all in common: an error even when missing ones are allowed.
  EXPECT_EQ(ErrorOf([&] {
              MatchPredictions({"x", "y"}, predictions, "pred.csv", true);
            }),
            "pred.csv: no prediction matches a training frame name (e.g. 'x')");
}

PoseTable Candidates(size_t n) {
  PoseTable table;
  table.extra_columns = {"source"};
  for (size_t i = 0; i < n; ++i) {
    table.Add(fmt::format("cand-{}-0", i),
              At(0.1 * static_cast<double>(i), 0.05),
              {fmt::format("f{}", i % 3)});
  }
  return table;
}

TEST(ScoreCandidates, ScoresTheShardsRowsAgainstComputePoseScores) {
  const std::vector<Pose> training = {At(0, 0), At(1, 0), At(0, 1), At(1, 1)};
  const std::vector<std::optional<Pose>> predictions = {At(0.1, 0), At(1, 0.2), At(0, 1), At(1, 1)};
  const PoseTable candidates = Candidates(10);
  PoseScoreOptions options;
  options.knn = 2;
  const Shard second{2, 2};
  const CandidateScores scores =
      ScoreCandidates(training, predictions, candidates, "candidates.csv", options, second);
  ASSERT_EQ(scores.table.size(), 5u);
  EXPECT_EQ(scores.table.names.front(), "cand-5-0");
  EXPECT_EQ(scores.table.sources.front(), "f2");
  const std::vector<Pose> rows(candidates.poses.begin() + 5, candidates.poses.end());
  const PoseScores direct = ComputePoseScores(training, predictions, rows, options);
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(*scores.table.raw[kDifficulty][i], direct.f_diff[i]);
    EXPECT_EQ(*scores.table.raw[kNovelty][i], direct.f_nov[i]);
    EXPECT_FALSE(scores.table.raw[kObservability][i].has_value());
    EXPECT_TRUE(scores.table.normalized[kNovelty][i].has_value());
  }
  EXPECT_EQ(scores.summary.training, 4u);
  // f_gs joins the q columns and V.
  ScoreTable table = scores.table;
  SetObservabilityScores({0.5, 0.1, 0.4, 0.2, 0.3}, &table);
  EXPECT_DOUBLE_EQ(*table.normalized[kObservability][0], 1.0);
  EXPECT_DOUBLE_EQ(*table.normalized[kObservability][1], 0.0);
  EXPECT_NE(table.value, scores.table.value);
}

TEST(ScoreCandidates, NeedsTheSourceColumn) {
  PoseTable plain;
  plain.Add("cand-0-0", At(0, 0));
  EXPECT_EQ(ErrorOf([&] {
              ScoreCandidates({At(0, 0), At(1, 0)}, {}, plain, "c.csv", PoseScoreOptions{});
            }),
            "c.csv:1: missing column 'source' (is this a candidates.csv?)");
}

}  // namespace
}  // namespace posecompass
