#include "posecompass/ranking/score_table.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

ScoreTable RandomTable(size_t n, bool with_gs) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> uniform;
  ScoreTable table;
  for (size_t i = 0; i < n; ++i) {
    table.names.push_back("cand-" + std::to_string(i) + "-0");
    Pose pose;
    pose.translation = Eigen::Vector3d(uniform(rng), uniform(rng), uniform(rng));
    table.poses.push_back(pose);
    table.sources.push_back("frame" + std::to_string(i));
    table.raw[kDifficulty].push_back(uniform(rng) * 1e-3);
    table.raw[kNovelty].push_back(std::round(uniform(rng) * 10));  // many ties
    table.raw[kObservability].push_back(with_gs ? std::optional<double>(uniform(rng))
                                                : std::nullopt);
  }
  NormalizeScores(&table);
  return table;
}

TEST(ScoreTable, RoundTripIsByteExact) {
  const ScoreTable table = RandomTable(200, true);
  const TempFolder dir("score_table");
  const fs::path path = dir / "roundtrip.csv";
  WriteScoreTable(path, table);
  const ScoreTable back = ReadScoreTable(path);
  EXPECT_EQ(FormatScoreTable(back), ReadTextFile(path));
  EXPECT_EQ(back.raw[kObservability][5], table.raw[kObservability][5]);
}

TEST(ScoreTable, MergedShardsEqualTheWhole) {
  const ScoreTable whole = RandomTable(101, false);
  const TempFolder dir("score_table");
  ScoreTable merged;
  for (size_t i = 1; i <= 4; ++i) {
    const Shard shard{i, 4};
    std::vector<size_t> rows;
    for (size_t r = shard.Begin(whole.size()); r < shard.End(whole.size()); ++r) rows.push_back(r);
    ScoreTable part = whole.Subset(rows);
    NormalizeScores(&part);  // each shard normalises over itself ...
    merged.Append(ReadScoreTable([&] {
      const fs::path path = dir / ("shard_" + std::to_string(i) + ".csv");
      WriteScoreTable(path, part);
      return path;
    }()));
  }
  NormalizeScores(&merged);  // ... and the merge re-normalises over the pool
  EXPECT_EQ(FormatScoreTable(merged), FormatScoreTable(whole));
  EXPECT_FALSE(whole.normalized[kObservability][0].has_value());
}

TEST(ScoreTable, PartialColumnAndBadShard) {
  ScoreTable table = RandomTable(5, true);
  table.raw[kObservability][2].reset();
  EXPECT_THROW(NormalizeScores(&table), InputError);
  EXPECT_THROW(ParseShard("0/4"), InputError);
  EXPECT_THROW(ParseShard("5/4"), InputError);
  EXPECT_THROW(ParseShard("2-4"), InputError);
  const Shard shard = ParseShard("2/3");
  EXPECT_EQ(shard.Begin(10), 3u);
  EXPECT_EQ(shard.End(10), 6u);
}

}  // namespace
}  // namespace posecompass
