// scores.csv and selected.csv (DESIGN §5), then what merge-scores does with
// them: NormalizeScores recomputes the q_ columns and V.
#include "fuzz/fuzz_target.h"
#include "posecompass/ranking/score_table.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using posecompass::fuzz::Check;
  posecompass::fuzz::ExpectOnlyInputError([&] {
    posecompass::ScoreTable table =
        posecompass::ParseScoreTable(posecompass::fuzz::Bytes(data, size), "fuzz.csv");
    const posecompass::ScoreTable again = posecompass::fuzz::ExpectNoError([&] {
      return posecompass::ParseScoreTable(posecompass::FormatScoreTable(table), "again.csv");
    });
    Check(again.names == table.names && again.sources == table.sources &&
          again.rank == table.rank && again.raw == table.raw);
    posecompass::NormalizeScores(&table);
    Check(table.value.size() == table.size());
  });
  return 0;
}
