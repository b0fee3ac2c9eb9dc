#include "posecompass/ranking/selection.h"

#include <algorithm>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

struct NamedStrategy {
  Strategy strategy;
  const char* name;
};
constexpr NamedStrategy kStrategyNames[] = {
    {Strategy::kNone, "none"},
    {Strategy::kRandom, "random"},
    {Strategy::kPoseCompass, "posecompass"},
    {Strategy::kDiff, "diff"},
    {Strategy::kNov, "nov"},
    {Strategy::kGs, "gs"},
    {Strategy::kDiffNov, "diff+nov"},
    {Strategy::kDiffGs, "diff+gs"},
    {Strategy::kNovGs, "nov+gs"},
    {Strategy::kPoseCompassDiverse, "posecompass-diverse"},
};

}  // namespace

Strategy ParseStrategy(std::string_view name, std::string_view where) {
  if (name == "diff+nov+gs") return Strategy::kPoseCompass;
  for (const auto& entry : kStrategyNames) {
    if (name == entry.name) return entry.strategy;
  }
  ThrowInputError(
      "{}: unknown strategy '{}' (none, random, posecompass, diff, nov, gs, diff+nov, "
      "diff+gs, nov+gs, posecompass-diverse, or table3 for the method's Table 3)",
      where,
      name);
}

std::string_view StrategyName(Strategy strategy) {
  for (const auto& entry : kStrategyNames) {
    if (entry.strategy == strategy) return entry.name;
  }
  return "?";
}

std::vector<Strategy> ParseStrategies(const std::vector<std::string>& names,
                                      std::string_view where) {
  std::vector<Strategy> parsed;
  for (const std::string& name : names) {
    if (name == "table3") {
      const std::vector<Strategy> all = AllStrategies();
      parsed.insert(parsed.end(), all.begin(), all.end());
    } else {
      parsed.push_back(ParseStrategy(name, where));
    }
  }
  std::vector<Strategy> strategies;
  for (const Strategy strategy : parsed) {
    PC_CHECK_INPUT(std::find(strategies.begin(), strategies.end(), strategy) == strategies.end(),
                   "{} names '{}' twice",
                   where,
                   StrategyName(strategy));
    strategies.push_back(strategy);
  }
  return strategies;
}

StrategyCriteria CriteriaOf(Strategy strategy) {
  switch (strategy) {
    case Strategy::kNone:
    case Strategy::kRandom:
      return {false, false, false};
    case Strategy::kPoseCompass:
    case Strategy::kPoseCompassDiverse:
      return {true, true, true};
    case Strategy::kDiff:
      return {true, false, false};
    case Strategy::kNov:
      return {false, true, false};
    case Strategy::kGs:
      return {false, false, true};
    case Strategy::kDiffNov:
      return {true, true, false};
    case Strategy::kDiffGs:
      return {true, false, true};
    case Strategy::kNovGs:
      return {false, true, true};
  }
  return {};
}

std::vector<Strategy> AllStrategies() {
  return {Strategy::kNone,
          Strategy::kRandom,
          Strategy::kDiff,
          Strategy::kNov,
          Strategy::kGs,
          Strategy::kDiffNov,
          Strategy::kDiffGs,
          Strategy::kNovGs,
          Strategy::kPoseCompass};
}

SelectOptions SelectOptions::ForStrategy(Strategy strategy,
                                         size_t k,
                                         const ValueOptions& exponents,
                                         size_t max_per_source,
                                         uint64_t seed) {
  SelectOptions options;
  options.k = k;
  options.random = strategy == Strategy::kRandom;
  options.value = exponents;
  if (!options.random) {
    const StrategyCriteria criteria = CriteriaOf(strategy);
    options.value.use_diff = criteria.diff;
    options.value.use_nov = criteria.nov;
    options.value.use_gs = criteria.gs;
  }
  options.max_per_source = max_per_source;
  options.seed = seed;
  options.diverse = strategy == Strategy::kPoseCompassDiverse;
  return options;
}

void SelectOptions::Check() const {
  value.Check();
  if (diverse) distance.Check();
}

namespace {

// The rows of the diverse selection, with V' at each pick written into `value`.
std::vector<size_t> SelectDiverseRows(const SelectOptions& options, ScoreTable* table) {
  std::vector<double> f_nov;
  for (const auto& value : table->raw[kNovelty]) {
    PC_CHECK_INPUT(value.has_value(),
                   "select: posecompass-diverse needs the f_nov column in every row (from "
                   "`score`)");
    f_nov.push_back(*value);
  }
  // A criterion that is absent is a factor 1 (nullopt), as in the top K.
  const std::vector<std::optional<double>> absent(table->size());
  const auto column = [&](Criterion c) -> const std::vector<std::optional<double>>& {
    return table->normalized[c].size() == table->size() ? table->normalized[c] : absent;
  };
  DiverseInputs inputs;
  inputs.poses = &table->poses;
  inputs.f_nov = &f_nov;
  inputs.q_diff = &column(kDifficulty);
  inputs.q_gs = &column(kObservability);
  inputs.groups = &table->sources;
  const std::vector<DiversePick> picks =
      SelectDiverse(inputs, options.k, options.value, options.distance, options.max_per_source);
  std::vector<size_t> rows;
  for (const DiversePick& pick : picks) {
    rows.push_back(pick.row);
    table->value[pick.row] = pick.value;
  }
  return rows;
}

}  // namespace

Selection SelectCandidates(const ScoreTable& scores, const SelectOptions& options) {
  options.Check();
  PC_CHECK_INPUT(options.k <= scores.size(),
                 "select: k = {} is more than the {} candidates",
                 options.k,
                 scores.size());
  ScoreTable table = scores;
  for (size_t i = 0; i < table.size(); ++i) {
    table.value[i] = CombineValue(table.normalized[kDifficulty][i],
                                  table.normalized[kNovelty][i],
                                  table.normalized[kObservability][i],
                                  options.value);
  }
  const std::vector<size_t> rows =
      options.random    ? SelectRandom(table.size(), options.k, options.seed)
      : options.diverse ? SelectDiverseRows(options, &table)
      : options.max_per_source > 0
          ? SelectTopKCapped(table.value, table.sources, options.k, options.max_per_source)
          : SelectTopK(table.value, options.k);
  Selection selection;
  selection.selected = table.Subset(rows);
  for (size_t r = 0; r < selection.selected.size(); ++r) {
    selection.selected.rank.push_back(static_cast<long long>(r));
  }
  const char* names[] = {"diff", "nov", "gs"};
  const bool on[] = {options.value.use_diff, options.value.use_nov, options.value.use_gs};
  for (int c = 0; c < kCriteria; ++c) {
    if (on[c] && !table.normalized[c].empty() && table.normalized[c].front().has_value()) {
      selection.criteria += std::string(selection.criteria.empty() ? "" : "+") + names[c];
    }
  }
  return selection;
}

}  // namespace posecompass
