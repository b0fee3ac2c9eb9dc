// posecompass demo: a self-contained run on generated data, no download.
// It writes a hand-held training trajectory and simulated zero-shot predictions,
// then runs candidates -> score -> select on them and prints a summary.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>

#include "posecompass/candidates/candidates.h"
#include "posecompass/cli/command_registry.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/ranking/ranking.h"
#include "posecompass/ranking/score_table.h"
#include "posecompass/synth/trajectory.h"
#include "posecompass/util/files.h"

namespace posecompass {
namespace {

struct DemoArguments {
  std::string out = "demo_out";
  bool quick = false;
  uint64_t seed = 0;
};

PoseTable NamedPoses(const std::vector<Pose>& poses, const std::string& prefix) {
  PoseTable table;
  for (size_t i = 0; i < poses.size(); ++i) table.Add(fmt::format("{}{:05d}.png", prefix, i), poses[i]);
  return table;
}

void RunDemo(const DemoArguments& args) {
  const auto start = std::chrono::steady_clock::now();
  const std::filesystem::path out = args.out;
  CreateDirectories(out);
  TrajectoryOptions trajectory;
  trajectory.frames = args.quick ? 200 : 1000;
  trajectory.seed = args.seed;
  const std::vector<Pose> train = GenerateHandheldTrajectory(trajectory);
  const std::vector<Pose> predicted = SimulatePredictions(train, 0.03, 0.40, 8.0, args.seed + 1);
  const PoseTable train_table = NamedPoses(train, "train/frame");
  WritePoseTable(out / "train.csv", train_table);
  PoseTable prediction_table = NamedPoses(predicted, "train/frame");
  WritePoseTable(out / "train_predictions.csv", prediction_table);

  CandidateOptions candidate_options;
  candidate_options.pool_size = args.quick ? 2000 : 10000;
  candidate_options.seed = args.seed;
  const auto pool = GenerateCandidates(train, candidate_options);
  PoseTable candidates;
  candidates.extra_columns = {"source"};
  std::vector<Pose> candidate_poses;
  for (const Candidate& c : pool) {
    candidates.Add(c.name, c.world_from_cam, {train_table.names[c.source]});
    candidate_poses.push_back(c.world_from_cam);
  }
  WritePoseTable(out / "candidates.csv", candidates);

  const std::vector<std::optional<Pose>> predictions(predicted.begin(), predicted.end());
  const PoseScores scores = ComputePoseScores(train, predictions, candidate_poses, PoseScoreOptions{});
  ScoreTable table;
  table.names = candidates.names;
  table.poses = candidate_poses;
  for (const auto& extra : candidates.extras) table.sources.push_back(extra[0]);
  table.raw[kDifficulty].assign(scores.f_diff.begin(), scores.f_diff.end());
  table.raw[kNovelty].assign(scores.f_nov.begin(), scores.f_nov.end());
  NormalizeScores(&table);
  WriteScoreTable(out / "scores.csv", table);

  const size_t k = train.size();
  const auto top = SelectTopK(table.value, k);
  ScoreTable selected = table.Subset(top);
  for (size_t r = 0; r < selected.size(); ++r) selected.rank.push_back(static_cast<long long>(r));
  WriteScoreTable(out / "selected.csv", selected);

  // How the selection differs from a random one of the same size.
  const auto random = SelectRandom(table.size(), k, args.seed);
  const auto mean_of = [&](const std::vector<size_t>& rows, const std::vector<double>& values) {
    double sum = 0.0;
    for (size_t row : rows) sum += values[row];
    return sum / static_cast<double>(rows.size());
  };
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  fmt::print(
      "PoseCompass demo ({} training poses, {} candidates, K = {})\n"
      "  sigma_t {:.3f} m, difficulty bandwidth h {:.3f}\n"
      "  mean f_diff: selected {:.3f} vs random {:.3f}\n"
      "  mean f_nov:  selected {:.3f} vs random {:.3f}\n"
      "  files in {}: train.csv train_predictions.csv candidates.csv scores.csv selected.csv\n"
      "  took {:.2f} s\n",
      train.size(), pool.size(), k, scores.summary.sigma_t, scores.summary.bandwidth,
      mean_of(top, scores.f_diff), mean_of(random, scores.f_diff), mean_of(top, scores.f_nov),
      mean_of(random, scores.f_nov), out.string(), seconds);
}

void SetUpDemo(CLI::App& app) {
  auto args = std::make_shared<DemoArguments>();
  CLI::App* command = app.add_subcommand("demo", "Run the method end to end on generated data");
  command->add_option("--out", args->out, "output folder")->capture_default_str();
  command->add_flag("--quick", args->quick, "a smaller run (for tests)");
  command->add_option("--seed", args->seed, "random seed")->capture_default_str();
  command->callback([args] { RunDemo(*args); });
}

}  // namespace

PC_REGISTER_COMMAND("demo", SetUpDemo);

}  // namespace posecompass
