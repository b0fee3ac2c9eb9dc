// Stage 2 of DESIGN §5 in pose space: localization difficulty (f_diff) and
// coverage novelty (f_nov), quantile normalisation, the value V and selection.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "posecompass/geometry/pose.h"

namespace posecompass {

struct PoseScoreOptions {
  size_t knn = 32;                         // k of the difficulty kernel (and of the bandwidth h)
  double lambda = 1.0;                     // weight of the angle (radians) in the hybrid distance
  std::optional<double> diff_bandwidth;    // h; default: median distance to the k-th nearest other
                                           // training pose
  bool allow_missing_predictions = false;  // skip (and count) training frames without a prediction

  void Check() const;
};

struct PoseScoreSummary {
  size_t training = 0;          // training poses
  size_t with_predictions = 0;  // of which have a prediction (difficulty uses these)
  double sigma_t = 0.0;         // metres
  double bandwidth = 0.0;       // h, in units of d (0 when there is no difficulty)
  double seconds_index = 0.0;   // building the search structures
  double seconds_query = 0.0;   // all candidate queries
};

struct PoseScores {
  std::vector<double> f_diff;  // [candidates], empty without predictions
  std::vector<double> f_nov;   // [candidates]
  PoseScoreSummary summary;
};

// f_diff and f_nov for every candidate. `predictions` is either empty (no
// difficulty) or holds one entry per training pose (std::nullopt: missing, an
// error unless allow_missing_predictions). Throws InputError for sigma_t = 0 or h = 0.
PoseScores ComputePoseScores(const std::vector<Pose>& training,
                             const std::vector<std::optional<Pose>>& predictions,
                             const std::vector<Pose>& candidates,
                             const PoseScoreOptions& options);

// The localization errors e_j = d(P_pred_j, P_gt_j) of DESIGN §5 (hybrid
// distance with sigma_t of `training` and `lambda`), std::nullopt where a frame
// has no prediction. `predictions` holds one entry per training pose.
// Throws InputError for sigma_t = 0.
std::vector<std::optional<double>> PredictionErrors(
    const std::vector<Pose>& training,
    const std::vector<std::optional<Pose>>& predictions,
    double lambda);

// ComputePoseScores with the errors e_j given directly ([training] in units of
// the hybrid distance d, std::nullopt: no prediction; empty: no difficulty), for
// callers that measure difficulty their own way. An error that is NaN, infinite
// or negative, or a count other than the training poses', is an InputError
// naming the index.
PoseScores ComputePoseScoresFromErrors(const std::vector<Pose>& training,
                                       const std::vector<std::optional<double>>& errors,
                                       const std::vector<Pose>& candidates,
                                       const PoseScoreOptions& options);

// q(x_i) = rank(x_i) / (n - 1), ranks 0..n-1 ascending, ties given their average
// rank; q = 1 when n = 1. NaN is an InputError naming `what`.
std::vector<double> QuantileNormalize(const std::vector<double>& values, std::string_view what);

// Exponents and switches of V = q_diff^alpha * (1 + q_nov)^beta * q_gs^gamma.
struct ValueOptions {
  double alpha = 1.5;
  double beta = 1.0;
  double gamma = 2.0;
  bool use_diff = true;  // off, or without input: a factor 1
  bool use_nov = true;
  bool use_gs = true;

  void Check() const;
};

// V for one candidate; a criterion that is switched off or missing is a factor 1.
double CombineValue(std::optional<double> q_diff,
                    std::optional<double> q_nov,
                    std::optional<double> q_gs,
                    const ValueOptions& options);

// The indices of the K largest values, best first, ties broken by index.
std::vector<size_t> SelectTopK(const std::vector<double>& values, size_t k);

// SelectTopK with at most `cap` rows per group (groups[i] is row i's group, e.g.
// the training frame a candidate perturbs): rows in value order, a row skipped
// when its group is full. Fewer than k rows when the caps run out.
std::vector<size_t> SelectTopKCapped(const std::vector<double>& values,
                                     const std::vector<std::string>& groups,
                                     size_t k,
                                     size_t cap);

// K indices drawn uniformly without replacement with the seed (draw order).
std::vector<size_t> SelectRandom(size_t n, size_t k, uint64_t seed);

}  // namespace posecompass
