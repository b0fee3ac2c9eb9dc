#include "posecompass/ranking/selection.h"

#include <gtest/gtest.h>

#include <random>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

ScoreTable Table(size_t n) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> uniform;
  ScoreTable table;
  for (size_t i = 0; i < n; ++i) {
    table.names.push_back("cand-" + std::to_string(i) + "-0");
    table.poses.emplace_back();
    table.sources.push_back("frame" + std::to_string(i % 4));
    for (int c = 0; c < kCriteria; ++c) table.raw[c].push_back(uniform(rng));
  }
  NormalizeScores(&table);
  return table;
}

TEST(Strategies, ParseNamesTable3AndRefuseRepeats) {
  EXPECT_EQ(ParseStrategies({"random", "diff+nov+gs"}, "where"),
            (std::vector<Strategy>{Strategy::kRandom, Strategy::kPoseCompass}));
  EXPECT_EQ(ParseStrategies({"table3"}, "where"), AllStrategies());
  EXPECT_THROW(ParseStrategies({"nov", "nov"}, "where"), InputError);
  EXPECT_THROW(ParseStrategies({"table3", "gs"}, "where"), InputError);
  EXPECT_THROW(ParseStrategy("best", "where"), InputError);
  for (const Strategy strategy : AllStrategies()) {
    EXPECT_EQ(ParseStrategy(StrategyName(strategy), "where"), strategy);
  }
}

TEST(SelectCandidates, TopKRandomAndCappedAgreeWithTheRankingFunctions) {
  const ScoreTable table = Table(40);
  SelectOptions options;
  options.k = 7;
  const Selection top = SelectCandidates(table, options);
  const std::vector<size_t> rows = SelectTopK(table.value, 7);
  ASSERT_EQ(top.selected.size(), 7u);
  for (size_t r = 0; r < rows.size(); ++r) {
    EXPECT_EQ(top.selected.names[r], table.names[rows[r]]);
    EXPECT_EQ(top.selected.rank[r], static_cast<long long>(r));
  }
  EXPECT_EQ(top.criteria, "diff+nov+gs");

  options.random = true;
  options.seed = 3;
  const std::vector<size_t> random = SelectRandom(table.size(), 7, 3);
  EXPECT_EQ(SelectCandidates(table, options).selected.names.back(), table.names[random.back()]);

  options.random = false;
  options.max_per_source = 1;  // four sources: at most four rows
  EXPECT_EQ(SelectCandidates(table, options).selected.size(), 4u);

  options.k = 41;
  EXPECT_THROW(SelectCandidates(table, options), InputError);
}

TEST(SelectCandidates, AStrategyRanksByItsCriteriaAndRandomKeepsTheFullValue) {
  const ScoreTable table = Table(30);
  const ValueOptions exponents;
  const Selection nov =
      SelectCandidates(table, SelectOptions::ForStrategy(Strategy::kNov, 5, exponents, 0, 0));
  EXPECT_EQ(nov.criteria, "nov");
  std::vector<double> q_nov;
  for (const auto& q : table.normalized[kNovelty]) q_nov.push_back(*q);
  EXPECT_EQ(nov.selected.names.front(), table.names[SelectTopK(q_nov, 1)[0]]);

  const Selection random =
      SelectCandidates(table, SelectOptions::ForStrategy(Strategy::kRandom, 5, exponents, 0, 9));
  const size_t first = SelectRandom(table.size(), 5, 9)[0];
  EXPECT_DOUBLE_EQ(random.selected.value.front(), table.value[first]);  // the full V
}

}  // namespace
}  // namespace posecompass
