#include "posecompass/ranking/candidate_scores.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <unordered_map>

#include "posecompass/util/error.h"

namespace posecompass {

std::vector<std::optional<Pose>> MatchPredictions(const std::vector<std::string>& frame_names,
                                                  const PoseTable& predictions,
                                                  const std::string& where,
                                                  bool allow_missing) {
  std::unordered_map<std::string, size_t> by_name;
  for (size_t i = 0; i < predictions.size(); ++i) by_name.emplace(predictions.names[i], i);
  std::vector<std::optional<Pose>> matched(frame_names.size());
  size_t missing = 0;
  for (size_t j = 0; j < frame_names.size(); ++j) {
    const auto found = by_name.find(frame_names[j]);
    if (found != by_name.end()) {
      matched[j] = predictions.poses[found->second];
    } else if (missing++ == 0) {
      spdlog::debug("no prediction for training frame {}", frame_names[j]);
    }
  }
  if (missing == 0) return matched;
  PC_CHECK_INPUT(missing < frame_names.size(),
                 "{}: no prediction matches a training frame name (e.g. '{}')",
                 where,
                 frame_names.front());
  const auto first = std::find_if(
      matched.begin(), matched.end(), [](const auto& pose) { return !pose.has_value(); });
  const std::string& first_name = frame_names[static_cast<size_t>(first - matched.begin())];
  PC_CHECK_INPUT(allow_missing,
                 "{}: no prediction for training frame '{}' ({} of {} missing; pass "
                 "--allow-missing-predictions to skip them)",
                 where,
                 first_name,
                 missing,
                 frame_names.size());
  spdlog::warn("{}: {} of {} training frames have no prediction (first: {}); skipped",
               where,
               missing,
               frame_names.size(),
               first_name);
  return matched;
}

CandidateScores ScoreCandidates(const std::vector<Pose>& training,
                                const std::vector<std::optional<Pose>>& predictions,
                                const PoseTable& candidates,
                                const std::string& where,
                                const PoseScoreOptions& options,
                                const Shard& shard) {
  options.Check();
  const int source = candidates.ExtraColumn("source");
  PC_CHECK_INPUT(source >= 0, "{}:1: missing column 'source' (is this a candidates.csv?)", where);
  CandidateScores scores;
  ScoreTable& table = scores.table;
  for (size_t i = shard.Begin(candidates.size()); i < shard.End(candidates.size()); ++i) {
    table.names.push_back(candidates.names[i]);
    table.poses.push_back(candidates.poses[i]);
    table.sources.push_back(candidates.extras[i][static_cast<size_t>(source)]);
  }
  const auto errors = predictions.empty() ? std::vector<std::optional<double>>{}
                                          : PredictionErrors(training, predictions, options.lambda);
  scores.summary = ScoreRows(training, errors, options, &table);
  return scores;
}

PoseScoreSummary ScoreRows(const std::vector<Pose>& training,
                           const std::vector<std::optional<double>>& errors,
                           const PoseScoreOptions& options,
                           ScoreTable* table) {
  const PoseScores pose_scores =
      ComputePoseScoresFromErrors(training, errors, table->poses, options);
  table->raw[kNovelty].assign(pose_scores.f_nov.begin(), pose_scores.f_nov.end());
  table->raw[kDifficulty].assign(table->size(), std::nullopt);
  for (size_t i = 0; i < pose_scores.f_diff.size(); ++i) {
    table->raw[kDifficulty][i] = pose_scores.f_diff[i];
  }
  NormalizeScores(table);
  return pose_scores.summary;
}

void SetObservabilityScores(const std::vector<double>& f_gs, ScoreTable* table) {
  PC_CHECK_INPUT(
      f_gs.size() == table->size(), "{} f_gs values for {} candidates", f_gs.size(), table->size());
  table->raw[kObservability].assign(f_gs.begin(), f_gs.end());
  NormalizeScores(table);
}

}  // namespace posecompass
