// The score stage in pose space (DESIGN §5): zero-shot predictions matched to
// the training frames, and the score table of a candidate pool (f_diff, f_nov;
// f_gs comes from observability). `score` and `run` both call these.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "posecompass/geometry/pose.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/ranking/ranking.h"
#include "posecompass/ranking/score_table.h"

namespace posecompass {

// One prediction per training frame, matched by name (std::nullopt where the
// table `where` has none). A missing prediction is an InputError unless
// `allow_missing` (then it is logged and skipped); no match at all always is.
std::vector<std::optional<Pose>> MatchPredictions(const std::vector<std::string>& frame_names,
                                                  const PoseTable& predictions,
                                                  const std::string& where,
                                                  bool allow_missing);

struct CandidateScores {
  ScoreTable table;  // the shard's rows with f_diff (with predictions), f_nov and the q columns
  PoseScoreSummary summary;
};

// Scores the rows of `shard` of a candidates.csv (`candidates`, read from
// `where`: its `source` column is required): f_diff and f_nov against the
// training poses, normalised over the shard. `predictions` is empty (no
// difficulty) or one per training pose, as MatchPredictions gives them.
CandidateScores ScoreCandidates(const std::vector<Pose>& training,
                                const std::vector<std::optional<Pose>>& predictions,
                                const PoseTable& candidates,
                                const std::string& where,
                                const PoseScoreOptions& options,
                                const Shard& shard = {});

// f_diff (from the errors e_j of the training frames, in units of the hybrid
// distance d as PredictionErrors gives them; empty: no difficulty) and f_nov for
// the rows of `table` (its names, poses and sources filled), then the q columns
// and V over them. ScoreCandidates does this after reading its rows.
PoseScoreSummary ScoreRows(const std::vector<Pose>& training,
                           const std::vector<std::optional<double>>& errors,
                           const PoseScoreOptions& options,
                           ScoreTable* table);

// Sets the f_gs column ([rows]) and recomputes the q columns and V.
void SetObservabilityScores(const std::vector<double>& f_gs, ScoreTable* table);

}  // namespace posecompass
