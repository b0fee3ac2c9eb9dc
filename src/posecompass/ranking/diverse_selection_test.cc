#include "posecompass/ranking/diverse_selection.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <limits>
#include <random>
#include <set>

#include "posecompass/ranking/score_table.h"
#include "posecompass/ranking/selection.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

Pose RandomPose(std::mt19937_64* rng, double spread) {
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  Pose pose;
  pose.translation = spread * Eigen::Vector3d(uniform(*rng), uniform(*rng), uniform(*rng));
  pose.rotation =
      Eigen::Quaterniond(1.0, 0.3 * uniform(*rng), 0.3 * uniform(*rng), 0.3 * uniform(*rng))
          .normalized();
  return pose;
}

// A pool of `n` candidates around random training poses, with f_nov their true
// distance to the training poses and random f_diff and f_gs.
struct Pool {
  std::vector<Pose> training;
  ScoreTable table;
  PoseDistanceOptions distance;
};

Pool RandomPool(size_t n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform;
  Pool pool;
  for (int j = 0; j < 12; ++j) pool.training.push_back(RandomPose(&rng, 2.0));
  pool.distance.sigma_t = ComputeSigmaT(pool.training);
  pool.distance.lambda = 1.0;
  for (size_t i = 0; i < n; ++i) {
    const Pose pose = RandomPose(&rng, 2.0);
    double nearest = std::numeric_limits<double>::infinity();
    for (const Pose& train : pool.training) {
      nearest = std::min(nearest, HybridDistance(pose, train, pool.distance.sigma_t, 1.0));
    }
    pool.table.names.push_back("cand-" + std::to_string(i) + "-0");
    pool.table.poses.push_back(pose);
    pool.table.sources.push_back("frame" + std::to_string(i % 12));
    pool.table.raw[kDifficulty].push_back(uniform(rng));
    pool.table.raw[kNovelty].push_back(nearest);
    pool.table.raw[kObservability].push_back(uniform(rng));
  }
  NormalizeScores(&pool.table);
  return pool;
}

SelectOptions DiverseOptions(const Pool& pool, size_t k) {
  SelectOptions options =
      SelectOptions::ForStrategy(Strategy::kPoseCompassDiverse, k, ValueOptions{}, 0, 0);
  options.distance = pool.distance;
  return options;
}

// The reference: every step recomputes f'_nov from the training poses and the
// picks so far, and q'_nov by quantile-normalising the original f_nov column
// with the row's own value replaced by f'_nov.
std::vector<std::string> BruteForceDiverse(const Pool& pool, size_t k) {
  const ScoreTable& table = pool.table;
  const size_t n = table.size();
  std::vector<double> f_nov;
  for (const auto& value : table.raw[kNovelty]) f_nov.push_back(*value);
  std::vector<size_t> picks;
  for (size_t step = 0; step < k; ++step) {
    double best_value = -1.0;
    size_t best = n;
    for (size_t i = 0; i < n; ++i) {
      if (std::find(picks.begin(), picks.end(), i) != picks.end()) continue;
      double moved = std::numeric_limits<double>::infinity();
      for (const Pose& train : pool.training) {
        moved = std::min(moved, HybridDistance(table.poses[i], train, pool.distance.sigma_t, 1.0));
      }
      for (const size_t pick : picks) {
        moved = std::min(
            moved, HybridDistance(table.poses[i], table.poses[pick], pool.distance.sigma_t, 1.0));
      }
      std::vector<double> column = f_nov;
      column[i] = moved;
      const double q_nov = QuantileNormalize(column, "reference")[i];
      const double value = CombineValue(
          table.normalized[kDifficulty][i], q_nov, table.normalized[kObservability][i], {});
      if (value > best_value) {
        best_value = value;
        best = i;
      }
    }
    picks.push_back(best);
  }
  std::vector<std::string> names;
  for (const size_t pick : picks) names.push_back(table.names[pick]);
  return names;
}

TEST(SelectDiverse, FirstPickIsThePlainTopOne) {
  const Pool pool = RandomPool(200, 1);
  const Selection diverse = SelectCandidates(pool.table, DiverseOptions(pool, 10));
  const Selection plain = SelectCandidates(
      pool.table, SelectOptions::ForStrategy(Strategy::kPoseCompass, 10, ValueOptions{}, 0, 0));
  ASSERT_EQ(diverse.selected.size(), 10u);
  EXPECT_EQ(diverse.selected.names.front(), plain.selected.names.front());
  EXPECT_DOUBLE_EQ(diverse.selected.value.front(), plain.selected.value.front());
  EXPECT_EQ(diverse.criteria, "diff+nov+gs");
  for (size_t r = 0; r < diverse.selected.size(); ++r) {
    EXPECT_EQ(diverse.selected.rank[r], static_cast<long long>(r));
  }
}

TEST(SelectDiverse, MatchesABruteForceReference) {
  for (const uint64_t seed : {2u, 3u, 4u}) {
    const Pool pool = RandomPool(60, seed);
    const Selection diverse = SelectCandidates(pool.table, DiverseOptions(pool, 20));
    EXPECT_EQ(diverse.selected.names, BruteForceDiverse(pool, 20)) << "seed " << seed;
  }
}

TEST(SelectDiverse, NeverPicksARowTwice) {
  const Pool pool = RandomPool(50, 5);
  const Selection diverse = SelectCandidates(pool.table, DiverseOptions(pool, 50));
  const std::set<std::string> names(diverse.selected.names.begin(), diverse.selected.names.end());
  EXPECT_EQ(names.size(), 50u);
  // Without novelty, V' is V: the plain top K, ties by row order.
  SelectOptions options = DiverseOptions(pool, 50);
  options.value.use_nov = false;
  SelectOptions top = SelectOptions::ForStrategy(Strategy::kPoseCompass, 50, ValueOptions{}, 0, 0);
  top.value.use_nov = false;
  EXPECT_EQ(SelectCandidates(pool.table, options).selected.names,
            SelectCandidates(pool.table, top).selected.names);
}

TEST(SelectDiverse, SpreadsOverTwoNearbyClusters) {
  // Two clusters of difficult candidates 0.5 m apart; cluster A lies a little
  // farther from the training poses than B, and observability is the same
  // everywhere, so the plain top K takes all of A. Easy candidates near the
  // training poses give the pool's f_nov its low end.
  std::vector<Pose> training;
  for (int j = 0; j < 4; ++j) {
    Pose pose;
    pose.translation = Eigen::Vector3d(-3.0 + 2.0 * j, 3.0, 0.0);
    training.push_back(pose);
  }
  const double sigma_t = ComputeSigmaT(training);
  ScoreTable table;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> jitter(-0.02, 0.02);
  for (int cluster = 0; cluster < 2; ++cluster) {
    for (int i = 0; i < 10; ++i) {
      Pose pose;
      pose.translation = Eigen::Vector3d(cluster * 0.5 + jitter(rng), jitter(rng), 0.0);
      double nearest = std::numeric_limits<double>::infinity();
      for (const Pose& train : training) {
        nearest = std::min(nearest, HybridDistance(pose, train, sigma_t, 1.0));
      }
      table.names.push_back(fmt::format("cand-{}-{}", cluster, i));
      table.poses.push_back(pose);
      table.sources.push_back(fmt::format("frame{}", cluster));
      table.raw[kDifficulty].push_back(1.0);
      table.raw[kNovelty].push_back(nearest);
      table.raw[kObservability].push_back(1.0);
    }
  }
  for (int i = 0; i < 40; ++i) {
    Pose pose = training[static_cast<size_t>(i % 4)];
    pose.translation.x() += 0.3 * std::abs(jitter(rng)) / 0.02;
    table.names.push_back(fmt::format("cand-easy-{}", i));
    table.poses.push_back(pose);
    table.sources.push_back(fmt::format("frame-easy{}", i % 4));
    table.raw[kDifficulty].push_back(0.0);
    table.raw[kNovelty].push_back(
        HybridDistance(pose, training[static_cast<size_t>(i % 4)], sigma_t, 1.0));
    table.raw[kObservability].push_back(1.0);
  }
  NormalizeScores(&table);
  const auto count_a = [](const ScoreTable& selected) {
    size_t a = 0;
    for (const std::string& source : selected.sources) a += source == "frame0";
    return a;
  };
  const Selection plain = SelectCandidates(
      table, SelectOptions::ForStrategy(Strategy::kPoseCompass, 6, ValueOptions{}, 0, 0));
  EXPECT_EQ(count_a(plain.selected), 6u);
  SelectOptions options =
      SelectOptions::ForStrategy(Strategy::kPoseCompassDiverse, 6, ValueOptions{}, 0, 0);
  options.distance = {sigma_t, 1.0};
  const Selection diverse = SelectCandidates(table, options);
  EXPECT_GT(count_a(diverse.selected), 0u);
  EXPECT_LT(count_a(diverse.selected), 6u);
  // V' falls as picks crowd the clusters, and the value column holds it.
  for (size_t r = 1; r < diverse.selected.size(); ++r) {
    EXPECT_LE(diverse.selected.value[r], diverse.selected.value[r - 1] + 1e-12);
  }
}

TEST(SelectDiverse, SamePicksOnAnyThreadCount) {
  const Pool pool = RandomPool(3000, 8);
  std::vector<std::string> one;
  {
    tbb::global_control control(tbb::global_control::max_allowed_parallelism, 1);
    one = SelectCandidates(pool.table, DiverseOptions(pool, 40)).selected.names;
  }
  tbb::global_control control(tbb::global_control::max_allowed_parallelism, 4);
  EXPECT_EQ(SelectCandidates(pool.table, DiverseOptions(pool, 40)).selected.names, one);
}

TEST(SelectDiverse, RefusesMissingDistanceAndNovelty) {
  Pool pool = RandomPool(10, 9);
  SelectOptions options = DiverseOptions(pool, 3);
  options.distance.sigma_t = 0.0;
  EXPECT_THROW(SelectCandidates(pool.table, options), InputError);
  pool.table.raw[kNovelty].assign(pool.table.size(), std::nullopt);
  NormalizeScores(&pool.table);
  EXPECT_THROW(SelectCandidates(pool.table, DiverseOptions(pool, 3)), InputError);
}

}  // namespace
}  // namespace posecompass
