// posecompass merge-scores: joins shards of `score --shard i/n` into one table,
// recomputing the quantile columns and V over the whole pool.
#include <spdlog/spdlog.h>

#include <unordered_set>

#include "posecompass/cli/cli_common.h"
#include "posecompass/cli/command_registry.h"
#include "posecompass/ranking/score_table.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

struct MergeArguments {
  std::vector<std::string> shards;
  std::string out;
};

void RunMerge(const MergeArguments& args) {
  CheckOutputPath(args.out, "--out");
  ScoreTable merged;
  for (const std::string& shard : args.shards) merged.Append(ReadScoreTable(shard));
  std::unordered_set<std::string> seen;
  for (const std::string& name : merged.names) {
    PC_CHECK_INPUT(seen.insert(name).second, "candidate {} appears in more than one shard", name);
  }
  merged.rank.clear();
  NormalizeScores(&merged);
  WriteScoreTable(args.out, merged);
  spdlog::info(
      "merged {} shards, {} candidates -> {}", args.shards.size(), merged.size(), args.out);
}

void SetUpMerge(CLI::App& app) {
  auto args = std::make_shared<MergeArguments>();
  CLI::App* command = app.add_subcommand(
      "merge-scores", "Join score shards (in shard order) and renormalise over the whole pool");
  command->add_option("shards", args->shards, "scores.csv of each shard, in order 1..n")
      ->required()
      ->check(CLI::ExistingFile);
  command->add_option("--out", args->out, "output scores.csv")->required();
  command->callback([args] { RunMerge(*args); });
}

}  // namespace

PC_REGISTER_COMMAND("merge-scores", SetUpMerge);

}  // namespace posecompass
