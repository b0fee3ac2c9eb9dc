// scores.csv and selected.csv (DESIGN §5): the candidate columns
// `name,tx,ty,tz,qw,qx,qy,qz,source`, then `f_diff,f_nov,f_gs,q_diff,q_nov,q_gs,value`
// (empty where not computed), and for selected.csv a final `rank` (0 = best).
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "posecompass/geometry/pose.h"
#include "posecompass/ranking/ranking.h"

namespace posecompass {

enum Criterion { kDifficulty = 0, kNovelty = 1, kObservability = 2 };
inline constexpr int kCriteria = 3;

struct ScoreTable {
  std::vector<std::string> names;                                 // [rows] cand-<i>-<m>
  std::vector<Pose> poses;                                        // [rows] world_from_cam
  std::vector<std::string> sources;                               // [rows] training frame names
  std::array<std::vector<std::optional<double>>, kCriteria> raw;  // f_diff, f_nov, f_gs
  std::array<std::vector<std::optional<double>>, kCriteria> normalized;  // q_diff, q_nov, q_gs
  std::vector<double> value;                                             // [rows] V
  std::vector<long long> rank;  // [rows] selected.csv only; empty otherwise

  size_t size() const { return names.size(); }
  // Appends the rows of `other` (same criteria present).
  void Append(const ScoreTable& other);
  // A table of the given rows, in that order.
  ScoreTable Subset(const std::vector<size_t>& rows) const;
};

// Recomputes the q_ columns over the whole table from the f_ columns (a criterion
// is present only if every row has it; a partial column is an InputError), and
// the value with `value_options`.
void NormalizeScores(ScoreTable* table, const ValueOptions& value_options = {});

// Reads scores.csv or selected.csv; throws InputError naming file, line and column.
ScoreTable ReadScoreTable(const std::filesystem::path& path);
// Same as ReadScoreTable on the text of a file; `file` stands for it in messages.
ScoreTable ParseScoreTable(std::string_view text, const std::string& file);
// Writes atomically; the rank column is written when `rank` is filled.
void WriteScoreTable(const std::filesystem::path& path, const ScoreTable& table);
std::string FormatScoreTable(const ScoreTable& table);

// Rows [floor((i-1) n / count), floor(i n / count)) of n rows for the 1-based shard
// i of `count`. Parses "i/count" with ParseShard; throws InputError on nonsense.
struct Shard {
  size_t index = 1;  // 1-based
  size_t count = 1;
  size_t Begin(size_t n) const { return (index - 1) * n / count; }
  size_t End(size_t n) const { return index * n / count; }
};
Shard ParseShard(const std::string& text);

}  // namespace posecompass
