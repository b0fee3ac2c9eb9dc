#include "posecompass/ranking/ranking.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include "posecompass/ranking/pose_index.h"
#include "posecompass/util/error.h"
#include "posecompass/util/random.h"
#include "posecompass/util/statistics.h"
#include "posecompass/util/stopwatch.h"

namespace posecompass {

void PoseScoreOptions::Check() const {
  PC_CHECK_INPUT(knn >= 1, "--knn must be at least 1 (got {})", knn);
  PC_CHECK_INPUT(std::isfinite(lambda) && lambda >= 0, "--lambda must be >= 0 (got {})", lambda);
  if (diff_bandwidth) {
    PC_CHECK_INPUT(std::isfinite(*diff_bandwidth) && *diff_bandwidth > 0,
                   "--diff-bandwidth must be positive (got {})",
                   *diff_bandwidth);
  }
}

std::vector<std::optional<double>> PredictionErrors(
    const std::vector<Pose>& training,
    const std::vector<std::optional<Pose>>& predictions,
    double lambda) {
  PC_ASSERT(predictions.size() == training.size(),
            "{} predictions for {} training poses",
            predictions.size(),
            training.size());
  const double sigma_t = ComputeSigmaT(training);
  PC_CHECK_INPUT(sigma_t > 0,
                 "sigma_t is 0: the training set has fewer than two distinct camera centres");
  std::vector<std::optional<double>> errors(training.size());
  for (size_t j = 0; j < training.size(); ++j) {
    if (predictions[j]) errors[j] = HybridDistance(*predictions[j], training[j], sigma_t, lambda);
  }
  return errors;
}

PoseScores ComputePoseScores(const std::vector<Pose>& training,
                             const std::vector<std::optional<Pose>>& predictions,
                             const std::vector<Pose>& candidates,
                             const PoseScoreOptions& options) {
  options.Check();
  PC_CHECK_INPUT(!training.empty(), "the training set is empty");
  const auto errors = predictions.empty() ? std::vector<std::optional<double>>{}
                                          : PredictionErrors(training, predictions, options.lambda);
  return ComputePoseScoresFromErrors(training, errors, candidates, options);
}

PoseScores ComputePoseScoresFromErrors(const std::vector<Pose>& training,
                                       const std::vector<std::optional<double>>& given_errors,
                                       const std::vector<Pose>& candidates,
                                       const PoseScoreOptions& options) {
  options.Check();
  PC_CHECK_INPUT(!training.empty(), "the training set is empty");
  PoseScores scores;
  PoseScoreSummary& summary = scores.summary;
  summary.training = training.size();
  summary.sigma_t = ComputeSigmaT(training);
  PC_CHECK_INPUT(summary.sigma_t > 0,
                 "sigma_t is 0: the training set has fewer than two distinct camera centres");
  const double sigma_t = summary.sigma_t;
  const double lambda = options.lambda;
  Stopwatch stopwatch;
  const PoseIndex all(training, sigma_t, lambda);

  // Difficulty: the training poses that have an error.
  const bool has_difficulty = !given_errors.empty();
  std::vector<Pose> scored;
  std::vector<double> errors;
  if (has_difficulty) {
    PC_CHECK_INPUT(given_errors.size() == training.size(),
                   "difficulty: {} errors for {} training poses",
                   given_errors.size(),
                   training.size());
    for (size_t j = 0; j < training.size(); ++j) {
      if (!given_errors[j]) continue;
      PC_CHECK_INPUT(std::isfinite(*given_errors[j]) && *given_errors[j] >= 0,
                     "difficulty: error {} is {} (expected a finite number >= 0)",
                     j,
                     *given_errors[j]);
      scored.push_back(training[j]);
      errors.push_back(*given_errors[j]);
    }
    summary.with_predictions = scored.size();
    PC_CHECK_INPUT(scored.size() == training.size() || options.allow_missing_predictions,
                   "{} of {} training frames have no prediction (pass --allow-missing-predictions "
                   "to skip them)",
                   training.size() - scored.size(),
                   training.size());
    PC_CHECK_INPUT(!scored.empty(), "no training frame has a prediction");
  }
  std::optional<PoseIndex> difficulty_index;
  if (has_difficulty) {
    difficulty_index.emplace(scored, sigma_t, lambda);
    if (options.diff_bandwidth) {
      summary.bandwidth = *options.diff_bandwidth;
    } else {
      PC_CHECK_INPUT(scored.size() >= 2,
                     "the bandwidth h needs at least two training frames with predictions (or set "
                     "--diff-bandwidth)");
      const size_t k = std::min(options.knn, scored.size() - 1);
      std::vector<double> kth(scored.size());
      tbb::parallel_for(tbb::blocked_range<size_t>(0, scored.size(), 64),
                        [&](const tbb::blocked_range<size_t>& range) {
                          std::vector<Neighbor> previous;  // consecutive frames are near: seeds
                          for (size_t j = range.begin(); j != range.end(); ++j) {
                            previous = difficulty_index->Nearest(
                                scored[j], k, static_cast<std::ptrdiff_t>(j), &previous);
                            kth[j] = previous.back().distance;
                          }
                        });
      summary.bandwidth = Median(std::move(kth));
      PC_CHECK_INPUT(summary.bandwidth > 0,
                     "the difficulty bandwidth h is 0 (many training poses coincide); set "
                     "--diff-bandwidth");
    }
  }
  summary.seconds_index = stopwatch.Lap();

  scores.f_nov.resize(candidates.size());
  if (has_difficulty) scores.f_diff.resize(candidates.size());
  const bool same_index = has_difficulty && scored.size() == training.size();
  const double two_h2 = 2.0 * summary.bandwidth * summary.bandwidth;
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, candidates.size(), 64),
      [&](const tbb::blocked_range<size_t>& range) {
        // Consecutive candidates are usually near each other (rows of one training
        // pose): the previous answer seeds the next search.
        std::vector<Neighbor> previous;
        std::vector<Neighbor> previous_nearest;
        for (size_t c = range.begin(); c != range.end(); ++c) {
          const Pose& candidate = candidates[c];
          if (!has_difficulty || !same_index) {
            previous_nearest = all.Nearest(candidate, 1, -1, &previous_nearest);
            scores.f_nov[c] = previous_nearest.front().distance;
            if (!has_difficulty) continue;
          }
          const auto neighbors = difficulty_index->Nearest(candidate, options.knn, -1, &previous);
          if (same_index) scores.f_nov[c] = neighbors.front().distance;
          previous = neighbors;
          const double d_min2 = neighbors.front().distance * neighbors.front().distance;
          double weighted = 0.0;
          double total = 0.0;
          for (const Neighbor& neighbor : neighbors) {
            const double w = std::exp(-(neighbor.distance * neighbor.distance - d_min2) / two_h2);
            weighted += w * errors[neighbor.index];
            total += w;
          }
          scores.f_diff[c] = weighted / total;
        }
      });
  summary.seconds_query = stopwatch.Seconds();
  return scores;
}

std::vector<double> QuantileNormalize(const std::vector<double>& values, std::string_view what) {
  const size_t n = values.size();
  for (size_t i = 0; i < n; ++i) {
    PC_CHECK_INPUT(!std::isnan(values[i]), "{}: value {} is NaN", what, i);
  }
  std::vector<double> q(n, 1.0);
  if (n <= 1) return q;
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(
      order.begin(), order.end(), [&](size_t a, size_t b) { return values[a] < values[b]; });
  size_t start = 0;
  while (start < n) {
    size_t end = start + 1;
    while (end < n && values[order[end]] == values[order[start]]) ++end;
    const double average_rank = 0.5 * static_cast<double>(start + end - 1);
    for (size_t r = start; r < end; ++r) q[order[r]] = average_rank / static_cast<double>(n - 1);
    start = end;
  }
  return q;
}

void ValueOptions::Check() const {
  for (const auto& [value, flag] :
       {std::pair{alpha, "--alpha"}, std::pair{beta, "--beta"}, std::pair{gamma, "--gamma"}}) {
    PC_CHECK_INPUT(
        std::isfinite(value) && value >= 0, "{} must be a number >= 0 (got {})", flag, value);
  }
}

double CombineValue(std::optional<double> q_diff,
                    std::optional<double> q_nov,
                    std::optional<double> q_gs,
                    const ValueOptions& options) {
  double value = 1.0;
  if (options.use_diff && q_diff) value *= std::pow(*q_diff, options.alpha);
  if (options.use_nov && q_nov) value *= std::pow(1.0 + *q_nov, options.beta);
  if (options.use_gs && q_gs) value *= std::pow(*q_gs, options.gamma);
  return value;
}

std::vector<size_t> SelectTopK(const std::vector<double>& values, size_t k) {
  std::vector<size_t> order(values.size());
  std::iota(order.begin(), order.end(), size_t{0});
  k = std::min(k, order.size());
  std::partial_sort(order.begin(),
                    order.begin() + static_cast<std::ptrdiff_t>(k),
                    order.end(),
                    [&](size_t a, size_t b) {
                      return values[a] > values[b] || (values[a] == values[b] && a < b);
                    });
  order.resize(k);
  return order;
}

std::vector<size_t> SelectTopKCapped(const std::vector<double>& values,
                                     const std::vector<std::string>& groups,
                                     size_t k,
                                     size_t cap) {
  PC_CHECK_INPUT(groups.size() == values.size(),
                 "select: {} groups for {} rows",
                 groups.size(),
                 values.size());
  const std::vector<size_t> order = SelectTopK(values, values.size());
  std::unordered_map<std::string_view, size_t> taken;
  std::vector<size_t> rows;
  for (const size_t row : order) {
    if (rows.size() == k) break;
    size_t& count = taken[groups[row]];
    if (count >= cap) continue;
    ++count;
    rows.push_back(row);
  }
  return rows;
}

std::vector<size_t> SelectRandom(size_t n, size_t k, uint64_t seed) {
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t{0});
  k = std::min(k, n);
  CounterRng rng(seed, 0x72616e646f6dULL, n);  // a stream of its own ("random", n)
  for (size_t i = 0; i < k; ++i) {
    const size_t j = i + static_cast<size_t>(rng.NextBelow(n - i));
    std::swap(order[i], order[j]);
  }
  order.resize(k);
  return order;
}

}  // namespace posecompass
