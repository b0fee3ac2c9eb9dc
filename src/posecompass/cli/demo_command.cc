// posecompass demo: the method end to end on a generated room, no download
// (DESIGN §8). It writes the room's "real" frames and ground-truth splat,
// then runs the whole pipeline (reconstruction of the splat from the frames,
// baseline, zero-shot difficulty,
// candidates, score, select, render, align, fine-tune, predict, eval, report)
// comparing none / random / PoseCompass / posecompass-diverse at K = N, with
// the oracle arms beside them; with the map-relative kind
// (the default) the image kind runs on the same room beside it; --seeds
// repeats it and reports the spread.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "posecompass/cli/command_registry.h"
#include "posecompass/cli/regressor_flags.h"
#include "posecompass/eval/coverage.h"
#include "posecompass/eval/evaluation.h"
#include "posecompass/experiment/regressor_stages.h"
#include "posecompass/pipeline/demo_scene.h"
#include "posecompass/pipeline/report.h"
#include "posecompass/pipeline/run_config.h"
#include "posecompass/ranking/selection.h"
#include "posecompass/regressor/common/regressor_options.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/statistics.h"
#include "posecompass/util/stopwatch.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

struct DemoArguments {
  std::string out = "demo_out";
  bool quick = false;
  uint64_t seed = 0;
  int seeds = 1;
  int threads = 0;
  std::string regressor = "map-relative";
  std::string coordinates = "network";              // map-relative: the coordinate source
  int refine_frames = FrameRefineOptions{}.frames;  // map-relative network: 0 = off
  bool compare_image = true;                        // map-relative: also the image kind's arms
  bool recheck = false;            // only the reconstruction check of a finished --out, again
  std::string test_walk = "walk";  // DemoSceneOptions::test_walk by name
};

constexpr const char* kArms[] = {"baseline",
                                 "none",
                                 "random",
                                 "posecompass",
                                 "posecompass-diverse",
                                 "oracle-splat",
                                 "oracle",
                                 "ransac-pnp",
                                 "none-pnp",
                                 "random-pnp",
                                 "posecompass-pnp",
                                 "posecompass-diverse-pnp",
                                 "oracle-splat-pnp",
                                 "oracle-pnp",
                                 "image baseline",
                                 "image none",
                                 "image random",
                                 "image posecompass"};
constexpr const char* kImagePrefix = "image ";

Json ArmJson(const Json& entry) {
  return {{"median_translation_cm", entry["median_translation_cm"]},
          {"median_rotation_deg", entry["median_rotation_deg"]},
          {"mean_translation_cm", entry["mean_translation_cm"]},
          {"mean_rotation_deg", entry["mean_rotation_deg"]}};
}

DemoSceneOptions SceneOptions(const DemoArguments& args, uint64_t seed) {
  DemoSceneOptions options;
  options.seed = seed;
  options.test_walk = ParseTestWalk(args.test_walk, "--test-walk");
  if (args.quick) {
    options.train_frames = 120;
    options.test_frames = 30;
  }
  return options;
}

RunConfig DemoConfig(const DemoArguments& args,
                     const DemoSceneFiles& files,
                     const fs::path& work,
                     uint64_t seed) {
  RunConfig config = DemoRunConfig(files, work, 0);
  config.seed = seed;
  config.candidates.pool_size = args.quick ? 2000 : 10000;
  config.observability.threads = args.threads;
  config.render.threads = args.threads;
  config.model.training.threads = args.threads;
  config.model.training.epochs = args.quick ? 15 : 40;
  config.model.folds.folds = args.quick ? 3 : 5;
  config.model.folds.block_size = 20;
  config.model.fold_epochs = args.quick ? 8 : 20;
  config.model.kind = ParseRegressorKind(args.regressor, "--regressor");
  config.model.map_relative.source = ParseCoordinateSource(args.coordinates, "--coordinates");
  config.model.map_relative.frame_refine.frames = args.refine_frames;
  if (args.quick) config.model.map_relative.training.epochs = 12;
  config.reconstruct.options.threads = args.threads;
  if (args.quick) {
    config.reconstruct.options.iterations = 300;
    config.reconstruct.options.max_gaussians = 30000;
    config.reconstruct.init_options.random_points = 20000;
  }
  // The run's default (1e-4) suits thousands of frames; with a few hundred,
  // 5 epochs are ~75 steps and leave the head where the baseline put it.
  config.finetune.training.learning_rate = 1e-3;
  config.WithReconstruction().Check();
  return config;
}

// The main terms of f_gs and their Spearman correlation with the true PSNR.
std::string TermCorrelationLine(const Json& check) {
  std::string line = "Spearman with PSNR per term of f_gs:";
  for (const Json& term : check["terms"]) {
    const std::string name = term["term"].get<std::string>();
    for (const char* shown : {"s", "mean_w", "mean_sig_a", "mean_g_hat_r", "mean_r", "mean_grad"}) {
      if (name == shown) {
        line += fmt::format(" {} {:.3f}", name, term["spearman_psnr"].get<double>());
      }
    }
  }
  for (const Json& variant : check["variants"]) {
    if (variant["variant"] != "paper") {
      line += fmt::format("; variant {} {:.3f}",
                          variant["variant"].get<std::string>(),
                          variant["spearman_psnr"].get<double>());
    }
  }
  if (!check.value("terms_match_scores", false))
    line += " (recomputed f_gs differs from scores.csv)";
  return line;
}

// The reconstruction check of a run's work folder into reconstruction_check.json
// and .csv, the report rewritten with it, and its figures logged.
Json CheckReconstruction(const DemoArguments& args,
                         const RunConfig& config,
                         const fs::path& work,
                         const DemoScene& scene) {
  const ReconstructionCheckResult checked = ReconstructionCheck(
      work, scene.ground_truth, scene.test, scene.camera, config.observability, 2000, args.threads);
  const Json& check = checked.json;
  WriteFileAtomic(work / "reconstruction_check.json", check.dump(2) + "\n");
  WriteFileAtomic(work / "reconstruction_check.csv", ReconstructionCheckCsv(checked));
  const ReportData report = LoadReportData(work);
  WriteFileAtomic(work / "report.html", RenderReportHtml(report));
  WriteFileAtomic(work / "results.json", ResultsJson(report).dump(2) + "\n");
  spdlog::info(
      "demo: reconstruction vs ground truth: test PSNR {:.2f} dB; Spearman(f_gs, PSNR) over {} "
      "candidates {:.3f}",
      check["test_psnr_vs_ground_truth"].get<double>(),
      check["candidates"].get<size_t>(),
      check["spearman_f_gs_psnr"].get<double>());
  spdlog::info("demo: {}", TermCorrelationLine(check));
  return check;
}

// --recheck: the check of a finished seed's folder again (the room rebuilt from
// the seed, the options from its run.json); nothing is trained or re-scored.
void RecheckSeed(const DemoArguments& args, const fs::path& folder, uint64_t seed) {
  const fs::path run_json = folder / "run.json";
  PC_CHECK_INPUT(fs::exists(run_json) && fs::exists(folder / "work" / "scores.csv"),
                 "--recheck: {} holds no finished demo run (run.json, work/scores.csv)",
                 folder.string());
  const RunConfig config = ParseRunConfig(ReadRunConfigJson(run_json), run_json.string());
  PC_CHECK_INPUT(config.seed == seed,
                 "--recheck: {} is the run of seed {}, not {}: give its --seed",
                 run_json.string(),
                 config.seed,
                 seed);
  const DemoScene scene = BuildDemoScene(SceneOptions(args, seed));
  const Json check = CheckReconstruction(args, config, folder / "work", scene);
  fmt::print("seed {}: reconstruction check in {}\n",
             seed,
             (folder / "work" / "reconstruction_check.json").string());
}

// One seed's results: label -> {median cm, median deg}.
Json RunSeed(const DemoArguments& args, const fs::path& folder, uint64_t seed) {
  const DemoSceneOptions options = SceneOptions(args, seed);
  spdlog::info("demo: building the room (seed {}, {} training and {} test frames)",
               seed,
               options.train_frames,
               options.test_frames);
  const DemoScene scene = BuildDemoScene(options);
  // How far the test split lies from the training split (DESIGN §5).
  const CoverageSummary split_coverage = TestToTrainCoverage(scene.test, scene.train);
  spdlog::info(
      "demo: the {} test split's {}", TestWalkName(options.test_walk), split_coverage.Report());
  const DemoSceneFiles files = WriteDemoScene(folder / "scene", scene, options);
  const RunConfig config = DemoConfig(args, files, folder / "work", seed);
  // The config as a file, to rerun or vary the run: posecompass run DIR/run.json --strategies
  // table3
  WriteFileAtomic(folder / "run.json", RunConfigJson(config).dump(2) + "\n");
  const PipelineSummary summary = RunExperiment(config);
  // Does observability find the views the reconstruction gets wrong? The
  // measured answer goes into the report (rewritten with it).
  const Json check = CheckReconstruction(args, config, config.work, scene);
  // The oracles are arms of the run (oracle.enabled), aligned and fine-tuned like the strategies.
  const Json eval = Json::parse(ReadTextFile(config.work / "eval.json"));
  Json result = {{"seed", seed},
                 {"seconds", summary.seconds},
                 {"test_walk", TestWalkName(options.test_walk)},
                 {"test_to_train_coverage", split_coverage.ToJson()},
                 {"arms", Json::object()}};
  result["reconstruction_check"] = check;
  const Json reconstruction = Json::parse(ReadTextFile(config.work / "reconstruction.json"));
  result["reconstruction"] = reconstruction;
  for (const char* label : kArms) {
    if (eval.contains(label)) result["arms"][label] = ArmJson(eval[label]);
  }
  if (config.model.kind == RegressorKind::kMapRelative && args.compare_image) {
    // The same room, pool and seed with the image kind, in its own work
    // folder, for the comparison the map-relative kind exists to win.
    DemoArguments image_args = args;
    image_args.regressor = "image";
    RunConfig image = DemoConfig(image_args, files, folder / "work-image", seed);
    // Scored and rendered with the same reconstruction, not a second one.
    image.reconstruct.enabled = false;
    image.splat = config.work / kReconstructionFile;
    // The arms of the comparison only: the oracles and the diverse selection
    // are the map-relative kind's rows, and each arm costs a fine-tune.
    image.select.strategies = {Strategy::kNone, Strategy::kRandom, Strategy::kPoseCompass};
    image.oracle = {};
    WriteFileAtomic(folder / "run-image.json", RunConfigJson(image).dump(2) + "\n");
    spdlog::info("demo: the image kind on the same room, for comparison");
    RunExperiment(image);
    const Json image_eval = Json::parse(ReadTextFile(image.work / "eval.json"));
    for (const char* label : {"baseline", "none", "random", "posecompass"}) {
      if (image_eval.contains(label)) {
        result["arms"][std::string(kImagePrefix) + label] = ArmJson(image_eval[label]);
      }
    }
  }
  // How close each selection comes to the test poses (a diagnostic).
  const Json results = Json::parse(ReadTextFile(config.work / "results.json"));
  Json coverage = Json::object();
  Json sources = Json::object();
  for (const auto& [name, entry] : results["strategies"].items()) {
    if (entry["test_to_nearest"].is_object())
      coverage[name] = entry["test_to_nearest"]["median_cm"];
    if (entry["sources"].is_object()) sources[name] = entry["sources"];
  }
  if (results["test_to_nearest_training"].is_object()) {
    coverage["training"] = results["test_to_nearest_training"]["median_cm"];
  }
  result["test_to_nearest_cm"] = coverage;
  result["sources"] = sources;        // where each selection's views come from
  Json arm_seconds = Json::object();  // fine-tune and render seconds of each arm
  for (const auto& [label, info] : results["finetune"].items()) {
    const std::string strategy = info.value("strategy", label);
    const Json render = results["strategies"].value(strategy, Json());
    arm_seconds[label] = {{"finetune", info.value("seconds", Json())},
                          {"render", render.is_object() ? render["render_seconds"] : Json()}};
  }
  result["arm_seconds"] = arm_seconds;
  fmt::print("seed {}: report in {}\n", seed, (config.work / "report.html").string());
  return result;
}

// Median over seeds of each arm's median errors, with the min and max.
Json Aggregate(const Json& runs) {
  Json arms = Json::object();
  for (const char* label : kArms) {
    for (const char* key : {"median_translation_cm", "median_rotation_deg"}) {
      std::vector<double> values;
      for (const Json& run : runs) {
        if (run["arms"].contains(label)) values.push_back(run["arms"][label][key].get<double>());
      }
      if (values.empty()) continue;
      arms[label][key] = {{"median", Median(values)},
                          {"min", *std::min_element(values.begin(), values.end())},
                          {"max", *std::max_element(values.begin(), values.end())},
                          {"values", values}};
    }
  }
  return arms;
}

void PrintTable(const Json& arms, size_t seeds) {
  fmt::print("\n{:<18} {:>26} {:>26}\n",
             "model",
             seeds > 1 ? "median cm [min, max]" : "median cm",
             seeds > 1 ? "median deg [min, max]" : "median deg");
  for (const auto& [label, entry] : arms.items()) {
    const auto cell = [&](const char* key) {
      const Json& value = entry[key];
      if (seeds == 1) return fmt::format("{:.2f}", value["median"].get<double>());
      return fmt::format("{:.2f} [{:.2f}, {:.2f}]",
                         value["median"].get<double>(),
                         value["min"].get<double>(),
                         value["max"].get<double>());
    };
    fmt::print("{:<18} {:>26} {:>26}\n",
               label,
               cell("median_translation_cm"),
               cell("median_rotation_deg"));
  }
}

void RunDemo(const DemoArguments& args) {
  PC_CHECK_INPUT(args.seeds >= 1, "--seeds must be at least 1, not {}", args.seeds);
  PC_CHECK_INPUT(args.threads >= 0, "--threads must be >= 0, not {}", args.threads);
  const Stopwatch stopwatch;
  const fs::path out = fs::absolute(args.out).lexically_normal();
  if (!args.recheck) CreateDirectories(out);  // --recheck reads a finished run only
  Json runs = Json::array();
  for (int i = 0; i < args.seeds; ++i) {
    const uint64_t seed = args.seed + static_cast<uint64_t>(i);
    const fs::path folder = args.seeds == 1 ? out : out / fmt::format("seed-{}", seed);
    if (args.recheck) {
      RecheckSeed(args, folder, seed);
    } else {
      runs.push_back(RunSeed(args, folder, seed));
    }
  }
  if (args.recheck) return;
  const double seconds = stopwatch.Seconds();
  const Json arms = Aggregate(runs);
  const Json summary = {{"quick", args.quick},
                        {"seeds", runs.size()},
                        {"first_seed", args.seed},
                        {"seconds", seconds},
                        {"arms", arms},
                        {"runs", runs}};
  WriteFileAtomic(out / "demo.json", summary.dump(2) + "\n");
  fmt::print(
      "\nPoseCompass demo: none / random / PoseCompass / posecompass-diverse at K = N, {} seed{}, "
      "test split\n",
      runs.size(),
      runs.size() == 1 ? "" : "s");
  PrintTable(arms, runs.size());
  fmt::print("\nmedian distance from a test pose to the nearest selected pose (cm):");
  for (const char* name : {"training", "random", "posecompass", "posecompass-diverse"}) {
    std::vector<double> values;
    for (const Json& run : runs) {
      if (run["test_to_nearest_cm"].contains(name)) {
        values.push_back(run["test_to_nearest_cm"][name].get<double>());
      }
    }
    if (!values.empty()) fmt::print("  {} {:.1f}", name, Median(values));
  }
  fmt::print("\n");
  // The first seed's: how many training frames each selection's views perturb.
  if (!runs.empty() && runs[0].contains("sources")) {
    fmt::print(
        "\nviews by source (seed {}): training frames / most from one / median d_m to test (m)\n",
        runs[0]["seed"].get<uint64_t>());
    for (const auto& [name, entry] : runs[0]["sources"].items()) {
      const Json& dm = entry["median_dm_to_test_m"];
      fmt::print("  {:<20} {:>5} {:>5} {:>8}\n",
                 name,
                 entry["training_frames"].get<size_t>(),
                 entry["most_from_one"].get<size_t>(),
                 dm.is_number() ? fmt::format("{:.3f}", dm.get<double>()) : std::string("-"));
    }
  }
  fmt::print(
      "\n(baseline: the model before fine-tuning; none: fine-tuned on the real frames only;\n"
      " posecompass-diverse: greedy by V with novelty against the poses already chosen;\n"
      " oracle-splat / oracle: fine-tuned with the reconstruction's (aligned) / the ground "
      "truth's (unaligned)\n renders at the test poses, diagnostics that look at the test poses "
      "and the ceiling of any selection;\n ransac-pnp: map-relative only, RANSAC-PnP on the "
      "baseline's coordinate maps, not a strategy;\n <arm>-pnp: RANSAC-PnP on that arm's own "
      "maps (the baseline's unless finetune.adapt reaches them);\n image ...: the image kind (a "
      "CNN APR) on the same room, pool and seed)\n"
      "took {:.1f} s; summary in {}\n",
      seconds,
      (out / "demo.json").string());
}

void SetUpDemo(CLI::App& app) {
  auto args = std::make_shared<DemoArguments>();
  CLI::App* command = app.add_subcommand(
      "demo",
      "Run the method end to end on a generated room: none vs random vs PoseCompass at K = N");
  command->add_option("--out", args->out, "output folder")->capture_default_str();
  command->add_flag("--quick", args->quick, "a smaller room, pool and training (for tests)");
  command->add_option("--seed", args->seed, "seed of the room, the pool and the training")
      ->capture_default_str();
  command->add_option("--seeds", args->seeds, "repeat over this many seeds (seed, seed + 1, ...)")
      ->capture_default_str();
  command->add_option("--threads", args->threads, "threads (0: all cores)")->capture_default_str();
  command
      ->add_option("--regressor",
                   args->regressor,
                   "map-relative (scene coordinates + pretrained pose head) or image (a CNN APR)")
      ->capture_default_str();
  command
      ->add_option("--coordinates",
                   args->coordinates,
                   "map-relative: network (the trained scene-coordinate network) or patch-index "
                   "(nearest training patches; nothing trained)")
      ->check(CLI::IsMember({"network", "patch-index"}))
      ->capture_default_str();
  AddRefineFramesOption(command, &args->refine_frames);
  command
      ->add_option("--compare-image",
                   args->compare_image,
                   "map-relative: also run the image kind on the same room (work-image/) and "
                   "report its arms beside: true or false")
      ->capture_default_str();
  command->add_flag("--recheck",
                    args->recheck,
                    "only redo the reconstruction check (f_gs and its terms against the true "
                    "render error) and the report of a finished run in --out, with the run's "
                    "--quick, --seed and --seeds; trains nothing");
  command
      ->add_option("--test-walk",
                   args->test_walk,
                   "the test split: walk (its own hand-held walk through the room, 7-Scenes-like "
                   "coverage) or near (the training curve shifted sideways by 12 cm, the split "
                   "of earlier figures)")
      ->check(CLI::IsMember({"walk", "near"}))
      ->capture_default_str();
  command->callback([args] { RunDemo(*args); });
}

}  // namespace

PC_REGISTER_COMMAND("demo", SetUpDemo);

}  // namespace posecompass
