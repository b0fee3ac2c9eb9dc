// posecompass score: the ranking criteria of DESIGN §5 for every candidate.
#include <spdlog/spdlog.h>

#include <algorithm>

#include "posecompass/cli/cli_common.h"
#include "posecompass/cli/command_registry.h"
#include "posecompass/image/image_io.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/observability/observability.h"
#include "posecompass/ranking/candidate_scores.h"
#include "posecompass/ranking/ranking.h"
#include "posecompass/ranking/score_table.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"

namespace posecompass {
namespace {

struct ScoreArguments {
  DatasetArgument train;
  ScaleArgument scale;
  std::string candidates;
  std::string predictions;
  std::string shard;
  PoseScoreOptions options;
  double diff_bandwidth = 0.0;
  SplatArgument splat;
  std::string camera;
  ObservabilityOptions observability;
  std::string gs_variant = "paper";
  std::string dump_views;
  std::vector<std::string> dump_candidates;
  int dump_count = 4;
  std::string out;
};

// The maps as 8-bit images: w and r are in [0, 1]; g_hat (mean 1) is shown as
// g_hat / 4, so the mean gradient is a dark grey and edges saturate.
void DumpViews(const std::filesystem::path& folder,
               const std::string& name,
               const ObservabilityViews& views) {
  const std::filesystem::path base = folder / name;
  WritePng(base.string() + "_I0.png", views.center.rgb);
  WritePng(base.string() + "_Iplus.png", views.plus.rgb);
  WritePng(base.string() + "_Iminus.png", views.minus.rgb);
  WritePng(base.string() + "_w.png", views.maps.weight);
  WritePng(base.string() + "_r.png", views.maps.ratio);
  Image gradient = views.maps.gradient;
  for (float& value : gradient.data) value *= 0.25f;
  WritePng(base.string() + "_ghat.png", gradient);
}

// f_gs for every candidate of the table, and the dumps asked for.
void ScoreObservability(const ScoreArguments& args, ScoreTable* table) {
  PC_CHECK_INPUT(!args.camera.empty(), "--splat needs --camera (a camera.json or a dataset)");
  const Intrinsics camera = ReadCamera(args.camera);
  const GaussianScene scene = args.splat.ReadScene();
  const PreparedScene prepared(scene);
  const ObservabilityScorer scorer(
      prepared, camera, args.splat.ReadSplatFromWorld(), args.observability);
  spdlog::info("observability: 3 renders of {}x{} per candidate, {} candidates",
               scorer.scoring_camera().width,
               scorer.scoring_camera().height,
               table->size());
  ObservabilitySummary summary;
  const auto scores = scorer.ScoreAll(table->poses, &summary);
  std::vector<double> f_gs;
  for (const ObservabilityScore& score : scores) f_gs.push_back(score.f_gs);
  SetObservabilityScores(f_gs, table);
  const double busy = summary.render_seconds + summary.maps_seconds;
  spdlog::info(
      "observability: {:.1f} s, {:.1f} candidates/s; renders {:.0f}% and maps {:.0f}% of the "
      "work, {:.3g} blends",
      summary.seconds,
      static_cast<double>(summary.candidates) / std::max(summary.seconds, 1e-9),
      100.0 * summary.render_seconds / std::max(busy, 1e-12),
      100.0 * summary.maps_seconds / std::max(busy, 1e-12),
      static_cast<double>(summary.blends));
  if (args.dump_views.empty()) return;
  CreateDirectories(args.dump_views);
  std::vector<size_t> rows;
  if (!args.dump_candidates.empty()) {
    for (const std::string& name : args.dump_candidates) {
      const auto found = std::find(table->names.begin(), table->names.end(), name);
      PC_CHECK_INPUT(
          found != table->names.end(), "--dump-candidates: no candidate named '{}'", name);
      rows.push_back(static_cast<size_t>(found - table->names.begin()));
    }
  } else {  // the best and the worst by f_gs
    std::vector<double> values(scores.size());
    for (size_t i = 0; i < scores.size(); ++i) values[i] = scores[i].f_gs;
    rows = SelectTopK(values, static_cast<size_t>(args.dump_count));
    for (double& value : values) value = -value;
    for (size_t row : SelectTopK(values, static_cast<size_t>(args.dump_count))) rows.push_back(row);
  }
  for (size_t row : rows) {
    ObservabilityViews views;
    scorer.Score(table->poses[row], &views);
    DumpViews(args.dump_views, table->names[row], views);
  }
  spdlog::info("wrote the views and maps of {} candidates to {}", rows.size(), args.dump_views);
}

void RunScore(ScoreArguments args, const CLI::App& command) {
  CheckOutputPath(args.out, "--out");
  args.scale.Check();
  args.observability.variant = ParseObservabilityVariant(args.gs_variant, "--gs-variant");
  if (args.splat.given()) args.observability.Check();
  if (command.count("--diff-bandwidth")) args.options.diff_bandwidth = args.diff_bandwidth;
  args.options.Check();
  const Dataset train = args.train.Read();
  const SceneScale scale = args.scale.Resolve(train, args.scale.Preset());
  // The f_gs offset is metres; the renders move the camera in scene units.
  args.observability.offset = scale.ToUnits(args.observability.offset);
  const PoseTable candidates = ReadPoseTable(args.candidates);
  const Shard shard = args.shard.empty() ? Shard{} : ParseShard(args.shard);
  if (!args.shard.empty()) {
    spdlog::info("shard {}/{}: candidates [{}, {}) of {}",
                 shard.index,
                 shard.count,
                 shard.Begin(candidates.size()),
                 shard.End(candidates.size()),
                 candidates.size());
  }
  const auto predictions = args.predictions.empty()
                               ? std::vector<std::optional<Pose>>{}
                               : MatchPredictions(train.Names(),
                                                  ReadPoseTable(args.predictions),
                                                  args.predictions,
                                                  args.options.allow_missing_predictions);
  CandidateScores scores =
      ScoreCandidates(train.Poses(), predictions, candidates, args.candidates, args.options, shard);
  if (predictions.empty()) spdlog::info("no --predictions: f_diff is left empty (factor 1 in V)");
  const auto& summary = scores.summary;
  spdlog::info("sigma_t {:.4g} {}, h {:.4g}, {} of {} training frames with predictions",
               summary.sigma_t,
               scale.source == ScaleSource::kMetric ? "m" : "units",
               summary.bandwidth,
               summary.with_predictions,
               summary.training);
  ScoreTable& table = scores.table;
  if (args.splat.given()) {
    ScoreObservability(args, &table);
  } else {
    spdlog::info("no --splat: f_gs is left empty (factor 1 in V)");
  }
  WriteScoreTable(args.out, table);
  spdlog::info("scored {} candidates in {:.3f} s (index {:.3f} s, queries {:.3f} s) -> {}",
               table.size(),
               summary.seconds_index + summary.seconds_query,
               summary.seconds_index,
               summary.seconds_query,
               args.out);
}

void SetUpScore(CLI::App& app) {
  auto args = std::make_shared<ScoreArguments>();
  CLI::App* command =
      app.add_subcommand("score", "Score candidates: difficulty, novelty (and observability)");
  args->train.Add(command, "--train", "training dataset (folder or file)");
  args->scale.Add(command, true);
  command->add_option("--candidates", args->candidates, "candidates.csv from `candidates`")
      ->required();
  command->add_option("--predictions",
                      args->predictions,
                      "pose CSV of zero-shot predictions for the training frames (for f_diff)");
  command->add_option("--knn", args->options.knn, "k nearest training poses of f_diff")
      ->capture_default_str();
  command
      ->add_option(
          "--lambda", args->options.lambda, "weight of the angle (radians) in the hybrid distance")
      ->capture_default_str();
  command->add_option("--diff-bandwidth",
                      args->diff_bandwidth,
                      "kernel bandwidth h of f_diff (default: median k-th neighbour distance)");
  command->add_flag("--allow-missing-predictions",
                    args->options.allow_missing_predictions,
                    "skip training frames without a prediction instead of failing");
  command->add_option("--shard",
                      args->shard,
                      "score only slice i of n of the candidates (1-based, e.g. 2/8); join with "
                      "merge-scores");
  args->splat.Add(command, false);
  command->add_option("--camera",
                      args->camera,
                      "camera.json ({width,height,fx,fy,cx,cy}) or a dataset with intrinsics; "
                      "needed with --splat");
  auto& gs = args->observability;
  command
      ->add_option("--scoring-width",
                   gs.scoring_width,
                   "width of the observability renders, pixels (camera scaled)")
      ->capture_default_str();
  command
      ->add_option("--gs-offset",
                   gs.offset,
                   "I+/I- offset along camera x, metres (in scene units: / --metres-per-unit)")
      ->capture_default_str();
  command->add_option("--gs-offset-deg", gs.offset_deg, "I+/I- turn about camera y, degrees")
      ->capture_default_str();
  command->add_option("--gate-opacity", gs.gates.opacity, "opacity gate threshold of w")
      ->capture_default_str();
  command->add_option("--gate-luminance", gs.gates.luminance, "luminance gate threshold of w")
      ->capture_default_str();
  command
      ->add_option(
          "--gate-entropy", gs.gates.entropy_bits, "local entropy gate threshold of w, bits")
      ->capture_default_str();
  command
      ->add_option("--gs-variant",
                   args->gs_variant,
                   "what the f_gs column holds: paper (s * mean(w g_hat r), DESIGN), no-ratio "
                   "(s * mean(w)) or coverage (s * mean(sig(a - 0.5)))")
      ->capture_default_str();
  command->add_option("--threads", gs.threads, "worker threads for rendering (0: all cores)")
      ->capture_default_str();
  command->add_option("--dump-views",
                      args->dump_views,
                      "write I0, I+, I- and the maps w, g_hat, r of chosen candidates here");
  command
      ->add_option("--dump-candidates",
                   args->dump_candidates,
                   "names of the candidates to dump (default: the best and worst by f_gs)")
      ->delimiter(',');
  command
      ->add_option("--dump-count",
                   args->dump_count,
                   "without --dump-candidates: how many best and worst to dump")
      ->capture_default_str();
  command->add_option("--out", args->out, "output scores.csv")->required();
  command->callback([args, command] { RunScore(*args, *command); });
}

}  // namespace

PC_REGISTER_COMMAND("score", SetUpScore);

}  // namespace posecompass
