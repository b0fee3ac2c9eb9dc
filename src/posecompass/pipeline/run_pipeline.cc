#include "posecompass/pipeline/run_pipeline.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <unordered_map>

#include "posecompass/eval/coverage.h"
#include "posecompass/eval/evaluation.h"
#include "posecompass/image/image_io.h"
#include "posecompass/image/ssim_loss.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/io/scene_units.h"
#include "posecompass/observability/observability.h"
#include "posecompass/pipeline/render_poses.h"
#include "posecompass/pipeline/report.h"
#include "posecompass/ranking/candidate_scores.h"
#include "posecompass/ranking/ranking.h"
#include "posecompass/ranking/score_table.h"
#include "posecompass/ranking/selection.h"
#include "posecompass/reconstruct/raster.h"
#include "posecompass/reconstruct/trainer.h"
#include "posecompass/reconstruct/views.h"
#include "posecompass/render/renderer.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/stopwatch.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;
namespace wf = work_files;

bool Evaluates(const RunConfig& config, const RunHooks& hooks) {
  return !config.eval.predictions.empty() || !hooks.extra_predictions.empty();
}

bool Renders(const RunConfig& config) {
  return !config.splat.empty() && config.render.enabled && !config.RenderedSets().empty();
}

// The zero-shot predictions of the training frames score reads, if any.
fs::path TrainPredictions(const RunConfig& config, const RunHooks& hooks) {
  if (!config.predictions.empty()) return config.predictions;
  if (!hooks.train_predictions.empty()) return config.work / hooks.train_predictions;
  return {};
}

// Whether the training dataset's format is metric (DESIGN §3 "Units"). A path
// that cannot be read counts as metric here: the dataset stage reports it.
bool TrainIsMetric(const RunConfig& config) {
  if (config.train_format != DatasetFormat::kAuto) return IsMetricFormat(config.train_format);
  try {
    return IsMetricFormat(DetectDatasetFormat(config.train));
  } catch (const InputError&) {
    return true;
  }
}

}  // namespace

// The scale of the run's datasets: of the training poses (work/train.csv, the
// dataset's poses as read), metric by the configured training format.
SceneScale RunSceneScale(const RunConfig& config, const std::vector<Pose>& train) {
  SceneScaleOptions options;
  options.metres_per_unit = config.metres_per_unit;
  options.typical_extent_m = TypicalExtentMetres(config.candidates.preset);
  return MakeSceneScale(train, TrainIsMetric(config), options);
}

namespace {

// What the scale depends on enters a stage's settings only where it can
// differ from 1: a metric run without metres_per_unit keeps its hashes.
void AddScaleSettings(const RunConfig& config, Json* settings) {
  if (!config.metres_per_unit && TrainIsMetric(config)) return;
  AddConfigSettings(config, {"metres_per_unit", "candidates.preset"}, settings);
}

// coverage.json: the summary of TestToTrainCoverage, then per test frame
// (test order) its figures and the name of its nearest training frame under d_m.
// With an assumed scale the per-frame lengths are scene units (d_units, centre_units).
Json CoverageFileJson(const CoverageSummary& coverage, const Dataset& test, const Dataset& train) {
  Json json = coverage.ToJson();
  const SceneScale& scale = coverage.scale;
  Json names = Json::array(), nearest = Json::array(), distance = Json::array(),
       centre = Json::array(), rotation = Json::array();
  for (size_t i = 0; i < test.frames.size(); ++i) {
    const NearestPose& frame = coverage.frames[i];
    names.push_back(test.frames[i].name);
    nearest.push_back(train.frames[frame.index].name);
    if (scale.Known()) {
      distance.push_back(frame.distance_m);
      centre.push_back(100.0 * coverage.nearest_centre_m[i]);
    } else {
      distance.push_back(scale.ToUnits(frame.distance_m));
      centre.push_back(scale.ToUnits(coverage.nearest_centre_m[i]));
    }
    rotation.push_back(frame.rotation_deg);
  }
  json["frames"] = {{"names", names},
                    {"nearest_train", nearest},
                    {scale.Known() ? "d_m" : "d_units", distance},
                    {scale.Known() ? "centre_cm" : "centre_units", centre},
                    {"rotation_deg", rotation}};
  return json;
}

PoseTable FramesTable(const Dataset& dataset) {
  PoseTable table;
  for (const Frame& frame : dataset.frames) table.Add(frame.name, frame.world_from_cam);
  return table;
}

Stage DatasetStage(const RunConfig& config, bool evaluates) {
  Stage stage;
  stage.name = "dataset";
  stage.always_run = true;  // reading poses is cheap; later stages hash what it writes
  AddConfigSettings(config, {"train", "train_format"}, &stage.settings);
  AddSplitSettings(config, &stage.settings);
  AddScaleSettings(config, &stage.settings);
  stage.outputs = {wf::kTrain};
  if (evaluates) {
    stage.outputs.push_back(wf::kTest);
    stage.outputs.push_back(wf::kCoverage);
  }
  if (!config.splat.empty()) stage.outputs.push_back(wf::kCamera);
  stage.run = [config, evaluates](const StageContext& context) {
    const Dataset train = ReadDataset(config.train, config.TrainDatasetOptions());
    PC_CHECK_INPUT(
        !train.frames.empty(), "{}: the training split has no frames", config.train.string());
    WritePoseTable(context.Output(wf::kTrain), FramesTable(train));
    spdlog::info("dataset: {} training frames from {}", train.frames.size(), config.train.string());
    const SceneScale scale = RunSceneScale(config, train.Poses());
    if (!scale.Known()) {
      spdlog::warn("{}", scale.Warning());
      spdlog::info("dataset: scene scale {}", scale.Describe());
    }
    if (evaluates) {
      const bool own = !config.test.empty();
      const Dataset test =
          ReadDataset(own ? config.test : config.train, config.TestDatasetOptions());
      WritePoseTable(context.Output(wf::kTest), FramesTable(test));
      spdlog::info("dataset: {} test frames", test.frames.size());
      // A property of the split, whatever the run does with it (DESIGN §5).
      Json coverage = {{"test_frames", 0}};
      if (!test.frames.empty()) {
        const CoverageSummary summary = TestToTrainCoverage(test.Poses(), train.Poses(), scale);
        spdlog::info("dataset: {}", summary.Report());
        coverage = CoverageFileJson(summary, test, train);
      }
      WriteFileAtomic(context.Output(wf::kCoverage), coverage.dump(2) + "\n");
    }
    if (!config.splat.empty()) {
      const Intrinsics camera = ReadCamera(config.camera.empty() ? config.train : config.camera);
      camera.Check("camera");
      WriteCameraJson(context.Output(wf::kCamera), camera);
    }
  };
  return stage;
}

// Trains the splat on the training frames (DESIGN §6 "Reconstruction"),
// resuming from work/reconstruction.checkpoint after an interruption.
Stage ReconstructStage(const RunConfig& config) {
  Stage stage;
  stage.name = "reconstruct";
  AddConfigSettings(config,
                    {"train_format",
                     "reconstruct.iterations",
                     "reconstruct.max_gaussians",
                     "reconstruct.sh_degree",
                     "reconstruct.width",
                     "reconstruct.init",
                     "reconstruct.random_points",
                     "reconstruct.visible_adam",
                     "seed"},
                    &stage.settings);
  AddSplitSettings(config, &stage.settings);
  stage.inputs = {config.train, config.work / wf::kCamera};
  stage.outputs = {wf::kReconstruction, wf::kReconstructionSummary, wf::kReconstructionViews};
  stage.run = [config](const StageContext& context) {
    DatasetOptions options = config.TrainDatasetOptions();
    options.pinhole_images = true;
    Dataset dataset = ReadDataset(config.train, options);
    dataset.intrinsics = ReadCamera(context.Work(wf::kCamera));
    const TrainingViews views = LoadTrainingViews(dataset, config.reconstruct.width);
    InitOptions init = config.reconstruct.init_options;
    init.seed = config.seed;
    ReconstructOptions training = config.reconstruct.options;
    training.seed = config.seed;
    std::string description;
    const GaussianScene initial = GaussiansFromPoints(
        ChooseInitialPoints(dataset, views, init, &description), training.sh_degree);
    spdlog::info("reconstruct: {} frames at {}x{}, {} iterations, start {}",
                 views.images.size(),
                 views.camera.width,
                 views.camera.height,
                 training.iterations,
                 description);
    TrainingRun run;
    run.checkpoint = context.work / "reconstruction.checkpoint";
    run.checkpoint_every = config.reconstruct.checkpoint_every;
    run.restart_foreign = true;
    const Stopwatch clock;
    const GaussianScene scene = RunReconstruction(views, initial, training, run);
    WritePly(context.Output(wf::kReconstruction), scene);
    Json summary = {{"frames", views.images.size()},
                    {"width", views.camera.width},
                    {"height", views.camera.height},
                    {"iterations", training.iterations},
                    {"init", description},
                    {"gaussians", scene.size()},
                    {"seconds", clock.Seconds()}};
    // The test split's frames, when the dataset has them with images: PSNR /
    // SSIM of the reconstruction's renders against them, and a few side by side.
    const fs::path views_folder = context.Output(wf::kReconstructionViews);
    CreateDirectories(views_folder);
    DatasetOptions test_options = config.TestDatasetOptions();
    test_options.pinhole_images = true;
    std::optional<TrainingViews> test;
    try {
      Dataset test_set =
          ReadDataset(config.test.empty() ? config.train : config.test, test_options);
      test_set.intrinsics = dataset.intrinsics;
      if (!test_set.frames.empty()) test = LoadTrainingViews(test_set, views.camera.width);
    } catch (const InputError& e) {
      spdlog::info("reconstruct: no test frames to evaluate on ({})", e.what());
    }
    if (test) {
      // Evenly spaced test frames: the render beside the frame.
      const size_t shown = std::min<size_t>(3, test->images.size());
      const size_t step = std::max<size_t>(1, test->images.size() / shown);
      const ViewQuality quality = EvaluateViews(
          scene, *test, training.background, training.threads, [&](size_t i, const Image& render) {
            if (i % step != 0 || i / step >= shown) return;
            WritePng(views_folder / fmt::format("test{}_render.png", i / step), render);
            WritePng(views_folder / fmt::format("test{}_frame.png", i / step), test->images[i]);
          });
      summary["test_frames"] = test->images.size();
      summary["test_psnr"] = quality.psnr;
      summary["test_ssim"] = quality.ssim;
      spdlog::info("reconstruct: test split PSNR {:.2f} dB, SSIM {:.3f} over {} frames",
                   quality.psnr,
                   quality.ssim,
                   test->images.size());
    }
    WriteFileAtomic(context.Output(wf::kReconstructionSummary), summary.dump(2) + "\n");
    spdlog::info("reconstruct: {} Gaussians", scene.size());
  };
  return stage;
}

Stage CandidatesStage(const RunConfig& config) {
  const CandidateOptions options = config.candidates.Resolve(config.seed);
  Stage stage;
  stage.name = "candidates";
  stage.settings = {{"pool_size", options.pool_size},
                    {"per_pose", options.per_pose},
                    {"max_translation", options.max_translation},
                    {"max_rotation_deg", options.max_rotation_deg},
                    {"box_margin", options.box_margin},
                    {"seed", options.seed}};
  AddScaleSettings(config, &stage.settings);
  stage.inputs = {config.work / wf::kTrain};
  stage.outputs = {wf::kCandidates};
  stage.run = [config](const StageContext& context) {
    const PoseTable train = ReadPoseTable(context.Work(wf::kTrain));
    // dt and the margin in the dataset's units.
    const CandidateOptions in_units =
        config.candidates.Resolve(config.seed, RunSceneScale(config, train.poses));
    const std::vector<Candidate> pool = GenerateCandidates(train.poses, in_units);
    WritePoseTable(context.Output(wf::kCandidates), CandidateTable(pool, train.names));
    spdlog::info(
        "candidates: {} ({} per training pose)", pool.size(), in_units.PerPose(train.size()));
  };
  return stage;
}

Stage ScoreStage(const RunConfig& config, const fs::path& train_predictions) {
  Stage stage;
  stage.name = "score";
  AddConfigSettings(
      config,
      {"score.knn", "score.lambda", "score.diff_bandwidth", "allow_missing_predictions"},
      &stage.settings);
  stage.settings["difficulty"] = !train_predictions.empty();
  stage.settings["observability"] = !config.splat.empty();
  AddConfigSettings(config, {"drop_invalid"}, &stage.settings);
  if (!config.splat.empty()) AddScaleSettings(config, &stage.settings);
  if (!config.splat.empty()) {
    AddConfigSettings(
        config, {"score.scoring_width", "score.gs_offset", "score.gs_offset_deg"}, &stage.settings);
    // Only a variant enters the settings: the paper's runs keep their hashes.
    if (config.observability.variant != ObservabilityVariant::kPaper) {
      AddConfigSettings(config, {"score.gs_variant"}, &stage.settings);
    }
  }
  stage.inputs = {config.work / wf::kTrain, config.work / wf::kCandidates};
  if (!train_predictions.empty()) stage.inputs.push_back(train_predictions);
  AddSplatInputs(config, &stage);
  stage.outputs = {wf::kScores};
  stage.run = [config, train_predictions](const StageContext& context) {
    const PoseTable train = ReadPoseTable(context.Work(wf::kTrain));
    const fs::path candidates_csv = context.Work(wf::kCandidates);
    const auto predictions = train_predictions.empty()
                                 ? std::vector<std::optional<Pose>>{}
                                 : MatchPredictions(train.names,
                                                    ReadPoseTable(train_predictions),
                                                    train_predictions.string(),
                                                    config.score.allow_missing_predictions);
    CandidateScores scores = ScoreCandidates(train.poses,
                                             predictions,
                                             ReadPoseTable(candidates_csv),
                                             candidates_csv.string(),
                                             config.score);
    ScoreTable& table = scores.table;
    const SceneScale scale = RunSceneScale(config, train.poses);
    if (!config.splat.empty()) {
      config.observability.Check();
      const GaussianScene scene = ReadSplat(config);
      const PreparedScene prepared(scene);
      ObservabilityOptions gs = config.observability;
      gs.offset = scale.ToUnits(gs.offset);  // metres -> the dataset's units
      const ObservabilityScorer scorer(
          prepared, ReadCamera(context.Work(wf::kCamera)), SplatFromWorld(config), gs);
      std::vector<double> f_gs;
      for (const ObservabilityScore& score : scorer.ScoreAll(table.poses))
        f_gs.push_back(score.f_gs);
      SetObservabilityScores(f_gs, &table);
    }
    WriteScoreTable(context.Output(wf::kScores), table);
    spdlog::info("score: {} candidates, sigma_t {:.4g} {}",
                 table.size(),
                 scores.summary.sigma_t,
                 scale.source == ScaleSource::kMetric ? "m" : "units");
  };
  return stage;
}

size_t SelectionSize(const RunConfig& config, size_t training, size_t pool) {
  const size_t k = config.SelectionSize(training);
  if (k > pool) spdlog::warn("select: k = {} is more than the {} candidates; taking all", k, pool);
  return std::min(k, pool);
}

// The test poses as the "selection" of an oracle arm: rows oracle-<i> in test
// order (rank i), the test frame's name as the source, no scores.
ScoreTable OracleSelection(const PoseTable& test) {
  ScoreTable table;
  for (size_t i = 0; i < test.size(); ++i) {
    table.names.push_back(fmt::format("oracle-{}", i));
    table.poses.push_back(test.poses[i]);
    table.sources.push_back(test.names[i]);
    for (int c = 0; c < kCriteria; ++c) {
      table.raw[c].push_back(std::nullopt);
      table.normalized[c].push_back(std::nullopt);
    }
    table.value.push_back(0.0);
    table.rank.push_back(static_cast<long long>(i));
  }
  return table;
}

Stage SelectStage(const RunConfig& config) {
  Stage stage;
  stage.name = "select";
  Json strategies = Json::array();
  for (const Strategy strategy : config.SelectingStrategies())
    strategies.push_back(StrategyName(strategy));
  AddConfigSettings(config, {"select.k"}, &stage.settings);
  stage.settings["largest_budget"] = config.LargestBudget();
  stage.settings["strategies"] = strategies;
  AddConfigSettings(
      config,
      {"select.alpha", "select.beta", "select.gamma", "select.max_per_source", "seed"},
      &stage.settings);
  const std::vector<std::string> oracles = config.OracleArms();
  const bool diverse = std::count(config.select.strategies.begin(),
                                  config.select.strategies.end(),
                                  Strategy::kPoseCompassDiverse) > 0;
  // Only what changes an output: the settings of a run without them stay as they were.
  if (diverse) AddConfigSettings(config, {"score.lambda"}, &stage.settings);
  if (!oracles.empty()) stage.settings["oracles"] = oracles;
  stage.inputs = {config.work / wf::kTrain, config.work / wf::kScores};
  if (!oracles.empty()) stage.inputs.push_back(config.work / wf::kTest);
  stage.outputs = {wf::kSelected};
  stage.run = [config, oracles](const StageContext& context) {
    const PoseTable train = ReadPoseTable(context.Work(wf::kTrain));
    const ScoreTable table = ReadScoreTable(context.Work(wf::kScores));
    const size_t k = SelectionSize(config, train.size(), table.size());
    CreateDirectories(context.Output(wf::kSelected));  // empty when only `none` runs
    for (const Strategy strategy : config.SelectingStrategies()) {
      SelectOptions options =
          SelectOptions::ForStrategy(strategy,
                                     k,
                                     config.select.value,
                                     static_cast<size_t>(config.select.max_per_source),
                                     config.seed);
      if (options.diverse) {
        options.distance.sigma_t = ComputeSigmaT(train.poses);
        options.distance.lambda = config.score.lambda;
      }
      const ScoreTable selected = SelectCandidates(table, options).selected;
      const std::string name = fmt::format("{}/{}.csv", wf::kSelected, StrategyName(strategy));
      WriteScoreTable(context.Output(name), selected);
      spdlog::info("select: {} poses by {}", selected.size(), StrategyName(strategy));
    }
    if (oracles.empty()) return;
    const ScoreTable oracle = OracleSelection(ReadPoseTable(context.Work(wf::kTest)));
    for (const std::string& arm : oracles) {
      WriteScoreTable(context.Output(fmt::format("{}/{}.csv", wf::kSelected, arm)), oracle);
      spdlog::info(
          "select: the {} test poses for {} (a diagnostic, not a strategy)", oracle.size(), arm);
    }
  };
  return stage;
}

// Renders one selection into a render folder, with render.json (frames, size, seconds).
void RenderSelection(const fs::path& folder,
                     const ScoreTable& selected,
                     const PreparedScene& scene,
                     const Similarity& splat_from_world,
                     const Intrinsics& camera,
                     Renderer* renderer) {
  RenderPosesOptions options;
  options.image_folder = "images/";
  const RenderPosesSummary summary = RenderPoses(
      renderer, scene, splat_from_world, selected.names, selected.poses, camera, folder, options);
  const Json info = {{"frames", selected.size()},
                     {"width", camera.width},
                     {"height", camera.height},
                     {"seconds", summary.seconds}};
  WriteFileAtomic(folder / "render.json", info.dump(2) + "\n");
}

// The best and worst candidates by the full value, with their observability maps.
void RenderViews(const fs::path& folder,
                 const ScoreTable& scores,
                 int count,
                 const ObservabilityScorer& scorer) {
  CreateDirectories(folder);
  std::vector<size_t> best = SelectTopK(scores.value, static_cast<size_t>(count));
  std::vector<double> negated = scores.value;
  for (double& value : negated) value = -value;
  std::vector<size_t> worst = SelectTopK(negated, static_cast<size_t>(count));
  Json list = Json::array();
  const auto dump = [&](size_t row, const std::string& kind, size_t place) {
    ObservabilityViews views;
    const ObservabilityScore score = scorer.Score(scores.poses[row], &views);
    const std::string base = fmt::format("{}-{}", kind, place);
    WritePng(folder / (base + "_I0.png"), views.center.rgb);
    WritePng(folder / (base + "_w.png"), views.maps.weight);
    WritePng(folder / (base + "_r.png"), views.maps.ratio);
    Image gradient = views.maps.gradient;  // g_hat has mean 1: shown as g_hat / 4
    for (float& value : gradient.data) value *= 0.25f;
    WritePng(folder / (base + "_ghat.png"), gradient);
    list.push_back({{"kind", kind},
                    {"place", place},
                    {"name", scores.names[row]},
                    {"value", scores.value[row]},
                    {"f_gs", score.f_gs},
                    {"ssim", score.ssim},
                    {"images",
                     {{"render", base + "_I0.png"},
                      {"w", base + "_w.png"},
                      {"r", base + "_r.png"},
                      {"g_hat", base + "_ghat.png"}}}});
  };
  for (size_t i = 0; i < best.size(); ++i) dump(best[i], "best", i);
  for (size_t i = 0; i < worst.size(); ++i) dump(worst[i], "worst", i);
  WriteFileAtomic(folder / "views.json", list.dump(2) + "\n");
}

Stage RenderStage(const RunConfig& config) {
  Stage stage;
  stage.name = "render";
  AddConfigSettings(config,
                    {"render.width",
                     "render.views",
                     "drop_invalid",
                     "score.scoring_width",
                     "score.gs_offset",
                     "score.gs_offset_deg"},
                    &stage.settings);
  if (config.observability.variant != ObservabilityVariant::kPaper) {
    AddConfigSettings(config, {"score.gs_variant"}, &stage.settings);
  }
  AddScaleSettings(config, &stage.settings);
  stage.inputs = {config.work / wf::kSelected, config.work / wf::kScores};
  if (config.metres_per_unit || !TrainIsMetric(config)) {
    stage.inputs.push_back(config.work / wf::kTrain);  // the scale's extent
  }
  AddSplatInputs(config, &stage);
  const std::vector<std::string> oracles = config.OracleArms();
  if (!oracles.empty()) stage.settings["oracles"] = oracles;
  if (!config.oracle.ground_truth.empty() && !oracles.empty()) {
    stage.inputs.push_back(config.oracle.ground_truth);
  }
  stage.outputs = {wf::kRenders, wf::kViews};
  stage.run = [config, oracles](const StageContext& context) {
    const GaussianScene scene = ReadSplat(config);
    const PreparedScene prepared(scene);
    const Similarity splat_from_world = SplatFromWorld(config);
    Intrinsics camera = ReadCamera(context.Work(wf::kCamera));
    if (config.render.width > 0) camera = camera.ScaledToWidth(config.render.width);
    RenderOptions options;
    options.threads = config.render.threads;
    Renderer renderer(options);
    CreateDirectories(context.Output(wf::kRenders));
    for (const Strategy strategy : config.SelectingStrategies()) {
      const std::string name(StrategyName(strategy));
      const ScoreTable selected =
          ReadScoreTable(context.Work(fmt::format("{}/{}.csv", wf::kSelected, name)));
      RenderSelection(context.Output(fmt::format("{}/{}", wf::kRenders, name)),
                      selected,
                      prepared,
                      splat_from_world,
                      camera,
                      &renderer);
      spdlog::info(
          "render: {} images of {}x{} for {}", selected.size(), camera.width, camera.height, name);
    }
    // The oracles: the same camera and splat frame; oracle renders the ground truth.
    std::optional<PreparedScene> ground_truth;
    for (const std::string& name : oracles) {
      const bool truth = name == kOracleArm;
      if (truth && !ground_truth) {
        SceneReadOptions read;
        read.drop_invalid = config.drop_invalid;
        ground_truth.emplace(ReadScene(config.oracle.ground_truth, read));
      }
      const ScoreTable selected =
          ReadScoreTable(context.Work(fmt::format("{}/{}.csv", wf::kSelected, name)));
      RenderSelection(context.Output(fmt::format("{}/{}", wf::kRenders, name)),
                      selected,
                      truth ? *ground_truth : prepared,
                      splat_from_world,
                      camera,
                      &renderer);
      spdlog::info("render: {} images of {}x{} for {} ({})",
                   selected.size(),
                   camera.width,
                   camera.height,
                   name,
                   truth ? config.oracle.ground_truth.string() : "the run's splat");
    }
    ObservabilityOptions gs = config.observability;
    gs.threads = config.render.threads;
    gs.offset = RunSceneScale(config, ReadPoseTable(context.Work(wf::kTrain)).poses)
                    .ToUnits(gs.offset);  // metres -> the dataset's units
    const ObservabilityScorer scorer(
        prepared, ReadCamera(context.Work(wf::kCamera)), splat_from_world, gs);
    RenderViews(context.Output(wf::kViews),
                ReadScoreTable(context.Work(wf::kScores)),
                config.render.views,
                scorer);
  };
  return stage;
}

Stage EvalStage(const RunConfig& config, const RunHooks& hooks) {
  std::map<std::string, fs::path> predictions = config.eval.predictions;
  for (const auto& [label, relative] : hooks.extra_predictions) {
    PC_CHECK_INPUT(predictions.count(label) == 0,
                   "eval.predictions: label '{}' given twice (it is also the label of a fine-tuned "
                   "model: rename it)",
                   label);
    predictions[label] = config.work / relative;
  }
  Stage stage;
  stage.name = "eval";
  Json labels = Json::array();
  for (const auto& [label, path] : predictions) labels.push_back(label);
  stage.settings["labels"] = labels;
  AddConfigSettings(config, {"eval.allow_missing_predictions"}, &stage.settings);
  AddScaleSettings(config, &stage.settings);
  stage.inputs = {config.work / wf::kTest};
  if (config.metres_per_unit || !TrainIsMetric(config)) {
    stage.inputs.push_back(config.work / wf::kTrain);  // the scale's extent
  }
  for (const auto& [label, path] : predictions) stage.inputs.push_back(path);
  stage.outputs = {wf::kEval, wf::kEvalFrames};
  stage.run = [config, predictions](const StageContext& context) {
    const Dataset test = ReadDataset(context.Work(wf::kTest));
    EvalOptions options = config.eval.options;
    options.scale = RunSceneScale(config, ReadPoseTable(context.Work(wf::kTrain)).poses);
    Json results = Json::object();
    Json frames = Json::object();
    for (const auto& [label, path] : predictions) {
      const EvalSummary summary = EvaluatePredictions(test.frames, ReadPoseTable(path), options);
      results[label] = summary.ToJson();
      if (options.scale.Known()) {
        frames[label] = {{"names", summary.names},
                         {"translation_cm", summary.translation_cm},
                         {"rotation_deg", summary.rotation_deg}};
        spdlog::info("eval {}: median {:.2f} cm / {:.2f} deg over {} frames",
                     label,
                     summary.median_translation_cm,
                     summary.median_rotation_deg,
                     summary.count);
      } else {
        frames[label] = {{"names", summary.names},
                         {"translation_units", summary.translation_units},
                         {"rotation_deg", summary.rotation_deg}};
        spdlog::info(
            "eval {}: median {:.4g} units ({:.2f}% of the scene extent) / {:.2f} deg over {} "
            "frames",
            label,
            summary.median_translation_units,
            100.0 * options.scale.Fraction(summary.median_translation_units),
            summary.median_rotation_deg,
            summary.count);
      }
    }
    WriteFileAtomic(context.Output(wf::kEval), results.dump(2) + "\n");
    WriteFileAtomic(context.Output(wf::kEvalFrames), frames.dump() + "\n");
  };
  return stage;
}

Stage ReportStage(const RunConfig& config, const std::vector<Stage>& earlier) {
  Stage stage;
  stage.name = "report";
  AddConfigSettings(config, {"select.strategies"}, &stage.settings);
  stage.settings["version"] = 2;  // 2: the coverage sections
  for (const Stage& before : earlier) {
    for (const std::string& output : before.outputs) stage.inputs.push_back(config.work / output);
  }
  stage.outputs = {wf::kReport, wf::kResults};
  stage.run = [](const StageContext& context) {
    const ReportData data = LoadReportData(context.work);
    WriteFileAtomic(context.Output(wf::kReport), RenderReportHtml(data));
    WriteFileAtomic(context.Output(wf::kResults), ResultsJson(data).dump(2) + "\n");
  };
  return stage;
}

}  // namespace

void AddSplatInputs(const RunConfig& config, Stage* stage) {
  if (config.splat.empty()) return;
  stage->inputs.push_back(config.splat);
  if (!config.splat_from_world.empty()) stage->inputs.push_back(config.splat_from_world);
  stage->inputs.push_back(config.work / wf::kCamera);
}

Similarity SplatFromWorld(const RunConfig& config) {
  return config.splat_from_world.empty() ? Similarity{} : ReadSimilarity(config.splat_from_world);
}

GaussianScene ReadSplat(const RunConfig& config) {
  SceneReadOptions options;
  options.drop_invalid = config.drop_invalid;
  return ReadScene(config.splat, options);
}

std::vector<Stage> BuildRunStages(const RunConfig& given, const RunHooks& hooks) {
  const RunConfig config = given.WithReconstruction();
  config.Check();
  const bool evaluates = Evaluates(config, hooks);
  std::vector<Stage> stages;
  stages.push_back(DatasetStage(config, evaluates));
  if (config.reconstruct.enabled) stages.push_back(ReconstructStage(config));
  for (const Stage& early : hooks.early_stages) stages.push_back(early);
  stages.push_back(CandidatesStage(config));
  stages.push_back(ScoreStage(config, TrainPredictions(config, hooks)));
  stages.push_back(SelectStage(config));
  if (Renders(config)) stages.push_back(RenderStage(config));
  for (const Stage& extra : hooks.extra_stages) stages.push_back(extra);
  if (evaluates) stages.push_back(EvalStage(config, hooks));
  if (config.report) stages.push_back(ReportStage(config, stages));
  return stages;
}

PipelineSummary RunPipeline(const RunConfig& config,
                            const PipelineOptions& options,
                            const RunHooks& hooks) {
  return RunStages(config.work, BuildRunStages(config, hooks), options);
}

}  // namespace posecompass
