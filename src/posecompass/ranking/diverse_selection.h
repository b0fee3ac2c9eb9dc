// The greedy diverse selection of DESIGN §5 ("Diverse selection",
// `posecompass-diverse`): the value V with the novelty term measured against
// the training poses and the poses chosen so far.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "posecompass/geometry/pose.h"
#include "posecompass/ranking/ranking.h"

namespace posecompass {

// The hybrid distance d of the run (DESIGN §5): sigma_t of the training centres
// (metres) and lambda (per radian).
struct PoseDistanceOptions {
  double sigma_t = 0.0;  // > 0
  double lambda = 1.0;   // >= 0

  // Throws InputError for sigma_t <= 0 or a negative lambda.
  void Check() const;
};

struct DiverseInputs {
  const std::vector<Pose>* poses = nullptr;                    // [rows] candidates
  const std::vector<double>* f_nov = nullptr;                  // [rows] original f_nov, d units
  const std::vector<std::optional<double>>* q_diff = nullptr;  // [rows] (nullopt: factor 1)
  const std::vector<std::optional<double>>* q_gs = nullptr;    // [rows] (nullopt: factor 1)
  const std::vector<std::string>* groups = nullptr;            // [rows] sources, for `cap` only
};

struct DiversePick {
  size_t row = 0;      // index into the candidates
  double value = 0.0;  // V' of the row at the step that picked it
};

// Greedy: f'_nov starts as f_nov; each of the K steps takes the row of largest
// V' = q_diff^alpha (1 + q'_nov)^beta q_gs^gamma (ties by row order; a row is
// taken once), then sets f'_nov(P) = min(f'_nov(P), d(P, chosen)) for every
// row. q'_nov(P) is the quantile of f'_nov(P) among the original f_nov values
// with P's own original value replaced by it: (#{j != P : f_nov_j < x} +
// #{j != P : f_nov_j == x} / 2) / (n - 1), so it equals q_nov (average rank)
// while f'_nov(P) = f_nov(P), and the first pick is the plain top-1 by V.
// `value.use_nov` off leaves V' = V (the top K, ties by order). `cap` > 0 skips
// rows whose group already holds `cap` picks (fewer than K when caps run out).
// O(K x rows) distances, parallel over rows; the same picks on any thread count.
std::vector<DiversePick> SelectDiverse(const DiverseInputs& inputs,
                                       size_t k,
                                       const ValueOptions& value,
                                       const PoseDistanceOptions& distance,
                                       size_t cap = 0);

}  // namespace posecompass
