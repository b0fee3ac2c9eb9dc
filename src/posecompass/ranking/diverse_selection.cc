#include "posecompass/ranking/diverse_selection.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <string_view>
#include <unordered_map>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

// q'_nov of DESIGN §5 for a row whose original value is `own`, now `x` <= own:
// its quantile within the original values (sorted ascending in `sorted`) with
// its own value replaced by x.
double MovedQuantile(const std::vector<double>& sorted, double own, double x) {
  const size_t n = sorted.size();
  if (n <= 1) return 1.0;
  const auto low = std::lower_bound(sorted.begin(), sorted.end(), x);
  const auto high = std::upper_bound(low, sorted.end(), x);
  const double less = static_cast<double>(low - sorted.begin());
  // The row's own original value is among the equal ones only while x == own
  // (x < own otherwise, and own is then neither below nor equal to x).
  const double equal_others = static_cast<double>(high - low) - (x == own ? 1.0 : 0.0);
  return (less + 0.5 * equal_others) / static_cast<double>(n - 1);
}

}  // namespace

void PoseDistanceOptions::Check() const {
  PC_CHECK_INPUT(std::isfinite(sigma_t) && sigma_t > 0,
                 "posecompass-diverse: sigma_t must be > 0 (got {}): the training set needs two "
                 "distinct camera centres",
                 sigma_t);
  PC_CHECK_INPUT(std::isfinite(lambda) && lambda >= 0, "--lambda must be >= 0 (got {})", lambda);
}

std::vector<DiversePick> SelectDiverse(const DiverseInputs& inputs,
                                       size_t k,
                                       const ValueOptions& value,
                                       const PoseDistanceOptions& distance,
                                       size_t cap) {
  value.Check();
  distance.Check();
  PC_ASSERT(inputs.poses && inputs.f_nov && inputs.q_diff && inputs.q_gs,
            "SelectDiverse: missing inputs");
  const std::vector<Pose>& poses = *inputs.poses;
  const size_t n = poses.size();
  PC_ASSERT(inputs.f_nov->size() == n && inputs.q_diff->size() == n && inputs.q_gs->size() == n,
            "SelectDiverse: columns of different lengths");
  PC_CHECK_INPUT(cap == 0 || (inputs.groups && inputs.groups->size() == n),
                 "select: {} groups for {} rows",
                 inputs.groups ? inputs.groups->size() : 0,
                 n);
  const std::vector<double>& f_nov = *inputs.f_nov;
  for (size_t i = 0; i < n; ++i) {
    PC_CHECK_INPUT(!std::isnan(f_nov[i]), "posecompass-diverse: f_nov of row {} is NaN", i);
  }
  std::vector<double> sorted = f_nov;
  std::sort(sorted.begin(), sorted.end());
  std::vector<double> moved = f_nov;  // f'_nov
  std::vector<double> current(n);     // V'
  std::vector<char> taken(n, 0);
  const auto update = [&](const Pose* chosen) {
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, n, 1024), [&](const tbb::blocked_range<size_t>& range) {
          for (size_t i = range.begin(); i != range.end(); ++i) {
            if (chosen) {
              moved[i] = std::min(
                  moved[i], HybridDistance(poses[i], *chosen, distance.sigma_t, distance.lambda));
            }
            current[i] = CombineValue((*inputs.q_diff)[i],
                                      MovedQuantile(sorted, f_nov[i], moved[i]),
                                      (*inputs.q_gs)[i],
                                      value);
          }
        });
  };
  update(nullptr);
  std::unordered_map<std::string_view, size_t> per_group;
  std::vector<DiversePick> picks;
  k = std::min(k, n);
  while (picks.size() < k) {
    // The serial argmax keeps ties by row order on any thread count.
    std::ptrdiff_t best = -1;
    for (size_t i = 0; i < n; ++i) {
      if (taken[i]) continue;
      if (cap > 0 && per_group[(*inputs.groups)[i]] >= cap) continue;
      if (best < 0 || current[i] > current[static_cast<size_t>(best)]) {
        best = static_cast<std::ptrdiff_t>(i);
      }
    }
    if (best < 0) break;  // every group is full
    const size_t row = static_cast<size_t>(best);
    taken[row] = 1;
    if (cap > 0) ++per_group[(*inputs.groups)[row]];
    picks.push_back({row, current[row]});
    if (picks.size() < k) update(&poses[row]);
  }
  return picks;
}

}  // namespace posecompass
