// posecompass score: the ranking criteria of DESIGN §5 for every candidate.
#include <spdlog/spdlog.h>

#include <unordered_map>

#include "posecompass/cli/cli_common.h"
#include "posecompass/cli/command_registry.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/ranking/ranking.h"
#include "posecompass/ranking/score_table.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

struct ScoreArguments {
  DatasetArgument train;
  std::string candidates;
  std::string predictions;
  std::string shard;
  PoseScoreOptions options;
  double diff_bandwidth = 0.0;
  std::string out;
};

// One prediction per training frame, matched by name (std::nullopt where missing).
std::vector<std::optional<Pose>> MatchPredictions(const Dataset& train,
                                                  const std::string& path,
                                                  bool allow_missing) {
  const PoseTable table = ReadPoseTable(path);
  std::unordered_map<std::string, size_t> by_name;
  for (size_t i = 0; i < table.size(); ++i) by_name.emplace(table.names[i], i);
  std::vector<std::optional<Pose>> predictions(train.frames.size());
  size_t missing = 0;
  for (size_t j = 0; j < train.frames.size(); ++j) {
    const auto found = by_name.find(train.frames[j].name);
    if (found != by_name.end()) {
      predictions[j] = table.poses[found->second];
    } else if (missing++ == 0) {
      spdlog::debug("no prediction for training frame {}", train.frames[j].name);
    }
  }
  if (missing > 0) {
    const auto first = std::find_if(predictions.begin(), predictions.end(),
                                    [](const auto& p) { return !p.has_value(); }) -
                       predictions.begin();
    PC_CHECK_INPUT(missing < train.frames.size(),
                   "{}: no prediction matches a training frame name (e.g. '{}')", path,
                   train.frames.front().name);
    const std::string& first_name = train.frames[static_cast<size_t>(first)].name;
    PC_CHECK_INPUT(allow_missing,
                   "{}: no prediction for training frame '{}' ({} of {} missing; pass "
                   "--allow-missing-predictions to skip them)",
                   path, first_name, missing, train.frames.size());
    spdlog::warn("{}: {} of {} training frames have no prediction (first: {}); skipped", path,
                 missing, train.frames.size(), first_name);
  }
  return predictions;
}

void RunScore(ScoreArguments args, const CLI::App& command) {
  CheckOutputPath(args.out, "--out");
  if (command.count("--diff-bandwidth")) args.options.diff_bandwidth = args.diff_bandwidth;
  args.options.Check();
  const Dataset train = args.train.Read();
  const PoseTable all = ReadPoseTable(args.candidates);
  const int source_column = all.ExtraColumn("source");
  PC_CHECK_INPUT(source_column >= 0, "{}:1: missing column 'source' (is this a candidates.csv?)",
                 args.candidates);
  const Shard shard = args.shard.empty() ? Shard{} : ParseShard(args.shard);
  const size_t begin = shard.Begin(all.size());
  const size_t end = shard.End(all.size());
  ScoreTable table;
  std::vector<Pose> candidates;
  for (size_t i = begin; i < end; ++i) {
    table.names.push_back(all.names[i]);
    table.poses.push_back(all.poses[i]);
    table.sources.push_back(all.extras[i][static_cast<size_t>(source_column)]);
    candidates.push_back(all.poses[i]);
  }
  if (!args.shard.empty()) {
    spdlog::info("shard {}/{}: candidates [{}, {}) of {}", shard.index, shard.count, begin, end,
                 all.size());
  }
  const auto predictions = args.predictions.empty()
                               ? std::vector<std::optional<Pose>>{}
                               : MatchPredictions(train, args.predictions,
                                                    args.options.allow_missing_predictions);
  if (predictions.empty()) spdlog::info("no --predictions: f_diff is left empty (factor 1 in V)");
  const PoseScores scores = ComputePoseScores(train.Poses(), predictions, candidates, args.options);
  const auto& summary = scores.summary;
  spdlog::info("sigma_t {:.4g} m, h {:.4g}, {} of {} training frames with predictions", summary.sigma_t,
               summary.bandwidth, summary.with_predictions, summary.training);
  table.raw[kNovelty].assign(scores.f_nov.begin(), scores.f_nov.end());
  table.raw[kDifficulty].assign(table.size(), std::nullopt);
  for (size_t i = 0; i < scores.f_diff.size(); ++i) table.raw[kDifficulty][i] = scores.f_diff[i];
  NormalizeScores(&table);
  WriteScoreTable(args.out, table);
  spdlog::info("scored {} candidates in {:.3f} s (index {:.3f} s, queries {:.3f} s) -> {}",
               table.size(), summary.seconds_index + summary.seconds_query, summary.seconds_index,
               summary.seconds_query, args.out);
}

void SetUpScore(CLI::App& app) {
  auto args = std::make_shared<ScoreArguments>();
  CLI::App* command =
      app.add_subcommand("score", "Score candidates: difficulty, novelty (and observability)");
  args->train.Add(command, "--train", "training dataset (folder or file)");
  command->add_option("--candidates", args->candidates, "candidates.csv from `candidates`")
      ->required();
  command->add_option("--predictions", args->predictions,
                      "pose CSV of zero-shot predictions for the training frames (for f_diff)");
  command->add_option("--knn", args->options.knn, "k nearest training poses of f_diff")
      ->capture_default_str();
  command->add_option("--lambda", args->options.lambda,
                      "weight of the angle (radians) in the hybrid distance")
      ->capture_default_str();
  command->add_option("--diff-bandwidth", args->diff_bandwidth,
                      "kernel bandwidth h of f_diff (default: median k-th neighbour distance)");
  command->add_flag("--allow-missing-predictions", args->options.allow_missing_predictions,
                    "skip training frames without a prediction instead of failing");
  command->add_option("--shard", args->shard,
                      "score only slice i of n of the candidates (1-based, e.g. 2/8); join with "
                      "merge-scores");
  command->add_option("--out", args->out, "output scores.csv")->required();
  command->callback([args, command] { RunScore(*args, *command); });
}

}  // namespace

PC_REGISTER_COMMAND("score", SetUpScore);

}  // namespace posecompass
