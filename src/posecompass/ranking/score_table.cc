#include "posecompass/ranking/score_table.h"

#include <fmt/format.h>

#include <cmath>

#include "posecompass/io/pose_table.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/numbers.h"

namespace posecompass {

namespace {
constexpr std::array<const char*, kCriteria> kRawColumns = {"f_diff", "f_nov", "f_gs"};
constexpr std::array<const char*, kCriteria> kNormalizedColumns = {"q_diff", "q_nov", "q_gs"};

std::optional<double> ParseOptional(const std::string& text, const std::string& where) {
  if (text.empty()) return std::nullopt;
  const double value = ParseDoubleOrThrow(text, where);
  PC_CHECK_INPUT(!std::isnan(value), "{}: NaN", where);
  return value;
}

std::string FormatOptional(const std::optional<double>& value) {
  return value ? FormatDouble(*value) : std::string();
}
}  // namespace

void ScoreTable::Append(const ScoreTable& other) {
  names.insert(names.end(), other.names.begin(), other.names.end());
  poses.insert(poses.end(), other.poses.begin(), other.poses.end());
  sources.insert(sources.end(), other.sources.begin(), other.sources.end());
  for (int c = 0; c < kCriteria; ++c) {
    raw[c].insert(raw[c].end(), other.raw[c].begin(), other.raw[c].end());
    normalized[c].insert(
        normalized[c].end(), other.normalized[c].begin(), other.normalized[c].end());
  }
  value.insert(value.end(), other.value.begin(), other.value.end());
  rank.insert(rank.end(), other.rank.begin(), other.rank.end());
}

ScoreTable ScoreTable::Subset(const std::vector<size_t>& rows) const {
  ScoreTable subset;
  for (size_t row : rows) {
    subset.names.push_back(names[row]);
    subset.poses.push_back(poses[row]);
    subset.sources.push_back(sources[row]);
    for (int c = 0; c < kCriteria; ++c) {
      subset.raw[c].push_back(raw[c][row]);
      subset.normalized[c].push_back(normalized[c][row]);
    }
    subset.value.push_back(value[row]);
    if (!rank.empty()) subset.rank.push_back(rank[row]);
  }
  return subset;
}

void NormalizeScores(ScoreTable* table, const ValueOptions& value_options) {
  const size_t n = table->size();
  for (int c = 0; c < kCriteria; ++c) {
    auto& raw = table->raw[c];
    raw.resize(n);
    size_t present = 0;
    for (const auto& v : raw) present += v.has_value() ? 1 : 0;
    table->normalized[c].assign(n, std::nullopt);
    if (present == 0) continue;
    PC_CHECK_INPUT(present == n,
                   "column {}: {} of {} rows are empty (a partial column)",
                   kRawColumns[c],
                   n - present,
                   n);
    std::vector<double> values(n);
    for (size_t i = 0; i < n; ++i) values[i] = *raw[i];
    const auto q = QuantileNormalize(values, kRawColumns[c]);
    for (size_t i = 0; i < n; ++i) table->normalized[c][i] = q[i];
  }
  table->value.resize(n);
  for (size_t i = 0; i < n; ++i) {
    table->value[i] = CombineValue(table->normalized[kDifficulty][i],
                                   table->normalized[kNovelty][i],
                                   table->normalized[kObservability][i],
                                   value_options);
  }
}

std::string FormatScoreTable(const ScoreTable& table) {
  PoseTable poses;
  poses.extra_columns = {"source", "f_diff", "f_nov", "f_gs", "q_diff", "q_nov", "q_gs", "value"};
  const bool ranked = !table.rank.empty();
  if (ranked) poses.extra_columns.emplace_back("rank");
  for (size_t i = 0; i < table.size(); ++i) {
    std::vector<std::string> extra = {table.sources[i]};
    for (int c = 0; c < kCriteria; ++c) extra.push_back(FormatOptional(table.raw[c][i]));
    for (int c = 0; c < kCriteria; ++c) extra.push_back(FormatOptional(table.normalized[c][i]));
    extra.push_back(FormatDouble(table.value[i]));
    if (ranked) extra.push_back(std::to_string(table.rank[i]));
    poses.Add(table.names[i], table.poses[i], std::move(extra));
  }
  return FormatPoseTable(poses);
}

void WriteScoreTable(const std::filesystem::path& path, const ScoreTable& table) {
  WriteFileAtomic(path, FormatScoreTable(table));
}

ScoreTable ReadScoreTable(const std::filesystem::path& path) {
  return ParseScoreTable(ReadTextFile(path), path.string());
}

ScoreTable ParseScoreTable(std::string_view text, const std::string& file) {
  const PoseTable poses = ParsePoseTable(text, file);
  const auto column = [&](const char* name) {
    const int index = poses.ExtraColumn(name);
    PC_CHECK_INPUT(index >= 0, "{}:1: missing column '{}' (is this a scores.csv?)", file, name);
    return static_cast<size_t>(index);
  };
  const size_t source = column("source");
  std::array<size_t, kCriteria> raw_columns{};
  std::array<size_t, kCriteria> normalized_columns{};
  for (int c = 0; c < kCriteria; ++c) {
    raw_columns[c] = column(kRawColumns[c]);
    normalized_columns[c] = column(kNormalizedColumns[c]);
  }
  const size_t value = column("value");
  const int rank = poses.ExtraColumn("rank");
  ScoreTable table;
  for (size_t i = 0; i < poses.size(); ++i) {
    const auto& extra = poses.extras[i];
    const auto where = [&](const char* name) {
      return fmt::format("{}:{} column {}", file, i + 2, name);
    };
    table.names.push_back(poses.names[i]);
    table.poses.push_back(poses.poses[i]);
    table.sources.push_back(extra[source]);
    for (int c = 0; c < kCriteria; ++c) {
      table.raw[c].push_back(ParseOptional(extra[raw_columns[c]], where(kRawColumns[c])));
      table.normalized[c].push_back(
          ParseOptional(extra[normalized_columns[c]], where(kNormalizedColumns[c])));
    }
    table.value.push_back(ParseDoubleOrThrow(extra[value], where("value")));
    if (rank >= 0) {
      table.rank.push_back(ParseIntOrThrow(extra[static_cast<size_t>(rank)], where("rank")));
    }
  }
  return table;
}

Shard ParseShard(const std::string& text) {
  const auto parts = SplitFields(text, '/');
  PC_CHECK_INPUT(parts.size() == 2, "--shard: expected i/n (for example 2/8), got '{}'", text);
  Shard shard;
  shard.index = static_cast<size_t>(ParseIntOrThrow(parts[0], "--shard i"));
  shard.count = static_cast<size_t>(ParseIntOrThrow(parts[1], "--shard n"));
  PC_CHECK_INPUT(shard.count >= 1 && shard.index >= 1 && shard.index <= shard.count,
                 "--shard: need 1 <= i <= n, got '{}'",
                 text);
  return shard;
}

}  // namespace posecompass
