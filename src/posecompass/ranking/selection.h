// Selection (DESIGN §5): the strategies that choose K candidates from a score
// table, and the one function that applies them (`select` and `run` call it).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "posecompass/ranking/diverse_selection.h"
#include "posecompass/ranking/ranking.h"
#include "posecompass/ranking/score_table.h"

namespace posecompass {

// Selection strategies: none (real frames only: nothing is selected or
// rendered, the regressor is fine-tuned on the real frames), random, the full
// value V, its ablations, and the greedy diverse selection by V (DESIGN §5
// "Diverse selection"; not in the method's paper).
enum class Strategy {
  kNone,
  kRandom,
  kPoseCompass,
  kDiff,
  kNov,
  kGs,
  kDiffNov,
  kDiffGs,
  kNovGs,
  kPoseCompassDiverse
};

// "none", "random", "posecompass" (also "diff+nov+gs"), "diff", "nov", "gs",
// "diff+nov", "diff+gs", "nov+gs", "posecompass-diverse"; the one place these names live. Parsing
// throws InputError naming `where` for any other name.
Strategy ParseStrategy(std::string_view name, std::string_view where);
std::string_view StrategyName(Strategy strategy);
// A list of names in order; "table3" stands for every strategy (the method's
// Table 3 rows). A strategy named twice is an InputError naming `where`.
std::vector<Strategy> ParseStrategies(const std::vector<std::string>& names,
                                      std::string_view where);
// The criteria a strategy multiplies into V (all false for none and random).
struct StrategyCriteria {
  bool diff = false;
  bool nov = false;
  bool gs = false;
};
StrategyCriteria CriteriaOf(Strategy strategy);
// Every strategy of the method's Table 3, in its order (none first);
// posecompass-diverse is not one of them.
std::vector<Strategy> AllStrategies();

struct SelectOptions {
  size_t k = 0;         // rows to keep (at most the table's)
  bool random = false;  // K rows uniformly at random with `seed`; else the top K by V
  ValueOptions value;   // V written to the value column, and ranked unless random
  // Top K only: at most this many rows of one source (training frame); 0: no cap.
  size_t max_per_source = 0;
  uint64_t seed = 0;  // of random
  // The greedy diverse selection by V (posecompass-diverse) instead of the top
  // K: it needs the f_nov column and `distance`. Its value column holds V' at
  // the step that picked the row (V with the novelty against the training
  // poses and the rows picked before it), so it falls with rank like the top
  // K's V; max_per_source caps it as it caps the top K.
  bool diverse = false;
  PoseDistanceOptions distance;  // sigma_t and lambda of d (diverse only)

  // The options of a strategy (not none): random keeps the full V in its value
  // column; the others rank by V over the criteria they name.
  static SelectOptions ForStrategy(Strategy strategy,
                                   size_t k,
                                   const ValueOptions& exponents,
                                   size_t max_per_source,
                                   uint64_t seed);
  // Throws InputError for negative exponents (and, when diverse, sigma_t <= 0).
  void Check() const;
};

struct Selection {
  ScoreTable selected;   // the chosen rows, best first, with rank 0..K-1 (selected.csv)
  std::string criteria;  // the criteria V used ("diff+nov+gs"), empty when none had input
};

// The value V of every row from the table's q columns, then the rows the options
// choose. Throws InputError when k exceeds the rows.
Selection SelectCandidates(const ScoreTable& scores, const SelectOptions& options);

}  // namespace posecompass
