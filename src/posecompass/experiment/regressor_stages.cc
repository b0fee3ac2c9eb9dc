#include "posecompass/experiment/regressor_stages.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <optional>
#include <tuple>
#include <unordered_map>

#include "posecompass/align/align_renders.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/ranking/ranking.h"
#include "posecompass/ranking/score_table.h"
#include "posecompass/regressor/any_regressor.h"
#include "posecompass/regressor/common/dataset_images.h"
#include "posecompass/regressor/image/pose_regressor.h"
#include "posecompass/regressor/map_relative/map_store.h"
#include "posecompass/regressor/out_of_fold.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/stopwatch.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

constexpr const char* kBaselineModel = "models/baseline.pt";
// The map-relative baseline's maps of the training and test frames
// (map_store.h): what every head-only fine-tune reads.
constexpr const char* kMapStore = "models/baseline_maps.bin";
constexpr const char* kZeroShot = "zero_shot.csv";
constexpr const char* kAligned = "aligned";  // <strategy>/ inside
constexpr const char* kPnpLabel = "ransac-pnp";

bool MapKind(const RunConfig& config) { return config.model.kind == RegressorKind::kMapRelative; }

fs::path HeadPath(const RunConfig& config) {
  return config.model.map_relative.head.empty() ? DefaultHeadPath()
                                                : config.model.map_relative.head;
}

std::string PredictionsFile(const std::string& label) {
  return fmt::format("predictions/{}.csv", label);
}

// The label of RANSAC-PnP on an arm's own maps (map-relative).
std::string PnpLabel(const std::string& arm) { return arm + "-pnp"; }

TrainOptions BaselineTraining(const RunConfig& config) {
  TrainOptions options = config.model.training;
  options.seed = config.seed;
  return options;
}

Json ModelJson(const RunConfig& config) {
  Json json = Json::object();
  if (MapKind(config)) {
    AddConfigSettings(
        config,
        {"model.regressor", "model.head", "model.coordinates", "model.coordinate_width"},
        &json);
    return json;
  }
  AddConfigSettings(
      config,
      {"model.input_width", "model.input_height", "model.head_hidden", "model.backbone"},
      &json);
  return json;
}

Json TrainingJson(const TrainOptions& options) {
  return {{"epochs", options.epochs},
          {"batch_size", options.batch_size},
          {"learning_rate", options.learning_rate},
          {"weight_decay", options.weight_decay},
          {"augment", options.augment},
          {"seed", options.seed},
          {"threads", ResolveThreads(options.threads)}};
}

DatasetOptions TrainSplit(const RunConfig& config) { return config.TrainDatasetOptions(); }

fs::path TestPath(const RunConfig& config) {
  return config.test.empty() ? config.train : config.test;
}

DatasetOptions TestSplit(const RunConfig& config) { return config.TestDatasetOptions(); }

fs::path BaselinePath(const RunConfig& config) {
  return config.model.baseline.empty() ? config.work / kBaselineModel : config.model.baseline;
}

// The datasets a stage reads images from (hashed by content).
void AddDatasetInputs(const RunConfig& config, Stage* stage) {
  AddSplitSettings(config, &stage->settings);
  stage->inputs.push_back(config.train);
  if (!config.test.empty()) stage->inputs.push_back(config.test);
  const fs::path& backbone = config.model.network.backbone_script;
  if (!backbone.empty() && !MapKind(config)) stage->inputs.push_back(backbone);
}

void WritePredictions(const fs::path& path,
                      const DatasetImages& data,
                      const std::vector<Pose>& poses) {
  PoseTable table;
  for (size_t i = 0; i < data.size(); ++i) table.Add(data.names[i], poses[i]);
  WritePoseTable(path, table);
}

// Which pose a map-relative stage's row reports, and how often the head's was
// the more supported of the two (results.json and the report read it).
Json PoseJson(PoseChoice choice, const MapPredictions& predictions) {
  return {{"choice", std::string(PoseChoiceName(choice))},
          {"head_supported", predictions.head_supported},
          {"frames", predictions.head.size()}};
}

Json SummaryJson(const TrainSummary& summary) {
  const Json last = summary.epochs.empty()
                        ? Json()
                        : Json{{"loss", summary.epochs.back().loss},
                               {"translation_loss", summary.epochs.back().translation_loss},
                               {"rotation_loss", summary.epochs.back().rotation_loss}};
  return {{"epochs", summary.epochs.size()},
          {"images", summary.images},
          {"seconds", summary.seconds},
          {"feature_seconds", summary.feature_seconds},
          {"final", last}};
}

// The real training and test images at a network's input size, decoded once
// per run and shared by the stages that read them (baseline, zero-shot, every
// fine-tune); a resumed run decodes them on first use. Renders are not kept:
// each fine-tune reads only its own strategy's.
class RealImages {
 public:
  explicit RealImages(const RunConfig& config) : config_(config) {}

  const DatasetImages& Train(int width, int height) { return Get(false, width, height); }
  const DatasetImages& Test(int width, int height) { return Get(true, width, height); }

 private:
  const DatasetImages& Get(bool test, int width, int height) {
    const auto key = std::make_tuple(test, width, height);
    auto found = sets_.find(key);
    if (found == sets_.end()) {
      DatasetImages data =
          test ? LoadDatasetImages(TestPath(config_), TestSplit(config_), width, height)
               : LoadDatasetImages(config_.train, TrainSplit(config_), width, height);
      // A test set of its own folder may repeat the training frames' names:
      // its images are named by the folder too, never taken for training frames.
      if (test && !config_.test.empty()) data.QualifyNames(config_.test.string());
      found = sets_.emplace(key, std::move(data)).first;
    }
    return found->second;
  }

  RunConfig config_;
  std::map<std::tuple<bool, int, int>, DatasetImages> sets_;
};
using SharedImages = std::shared_ptr<RealImages>;

// Test-split predictions of a model into `path`.
void PredictTest(const RunConfig& config,
                 RealImages* images,
                 const AnyRegressor& regressor,
                 const fs::path& path) {
  const DatasetImages& test = images->Test(regressor.input_width(), regressor.input_height());
  WritePredictions(path, test, regressor.Predict(test.images, config.model.training.threads));
}

// The maps of `data`'s frames and their RANSAC-PnP poses, keyed by frame name.
StoredMaps StoreMaps(const MapRegressor& regressor, const DatasetImages& data, int threads) {
  StoredMaps part;
  part.names = data.names;
  part.maps = regressor.PredictCoordinates(data.images, threads);
  part.starts = regressor.StartPoses(part.maps, threads);
  return part;
}

// The store of a map-relative baseline (map_store.h): every training and
// test frame's map and start pose, with the seconds each part took.
MapStore ComputeMapStore(const MapRegressor& regressor,
                         RealImages* images,
                         int threads,
                         Json* info) {
  const int width = regressor.info().coordinates.input_width;
  const int height = regressor.info().coordinates.input_height;
  const DatasetImages& train = images->Train(width, height);
  const DatasetImages& test = images->Test(width, height);
  MapStore store;
  const Stopwatch train_watch;
  store.train = StoreMaps(regressor, train, threads);
  const double train_seconds = train_watch.Seconds();
  const Stopwatch test_watch;
  store.test = StoreMaps(regressor, test, threads);
  (*info)["map_store"] = {{"train_frames", train.size()},
                          {"test_frames", test.size()},
                          {"train_seconds", train_seconds},
                          {"test_seconds", test_watch.Seconds()}};
  spdlog::info("baseline: the maps of {} training and {} test frames stored ({:.1f} s, {:.1f} s)",
               train.size(),
               test.size(),
               train_seconds,
               test_watch.Seconds());
  return store;
}

// The map-relative baseline: the scene-coordinate network trained on the
// splat's depth at the training frames, beside the pretrained head; its
// stored maps, its RANSAC-PnP predictions and the network's 3D errors go
// with it.
AnyRegressor TrainMapBaseline(const RunConfig& config,
                              RealImages* images,
                              const StageContext& context,
                              MapStore* store,
                              Json* info) {
  MapTrainingOptions options = config.model.map_relative;
  options.head = HeadPath(config);
  options.training.seed = config.seed;
  options.training.threads = config.model.training.threads;
  options.Check();
  const Intrinsics camera = ReadCamera(context.Work(work_files::kCamera));
  const auto [width, height] = MapInputSize(options.head, camera);
  const DatasetImages& data = images->Train(width, height);
  const GaussianScene splat = ReadSplat(config);
  const Similarity splat_from_world = SplatFromWorld(config);
  spdlog::info("baseline: training the scene-coordinate network on {} real frames for {} epochs",
               data.size(),
               options.training.epochs);
  MapTrainingReport report;
  MapRegressor regressor =
      TrainMapRegressor(data.images, data.poses, camera, splat, splat_from_world, options, &report);
  *store = ComputeMapStore(regressor, images, options.training.threads, info);
  const DatasetImages& test = images->Test(width, height);
  const std::vector<CoordinateMap> test_targets = SplatCoordinateTargets(
      splat, splat_from_world, test.poses, regressor.info().camera, options.training.threads);
  const double test_error = MedianCoordinateError(store->test.maps, test_targets);
  const MapPredictions predictions =
      regressor.PredictFromMaps(store->test.maps, store->test.starts, options.training.threads);
  const int failures = predictions.pnp_failures;
  WritePredictions(context.Output(PredictionsFile(kPnpLabel)), test, predictions.pnp);
  spdlog::info(
      "baseline: coordinate network median 3D error {:.3f} m on the test frames (against "
      "the splat's depth); RANSAC-PnP found no pose for {} of {} test frames",
      test_error,
      failures,
      test.size());
  (*info)["real_frames"] = data.size();
  // The errors are in the dataset's units: metres where its scale is known,
  // else named so.
  const SceneScale scale = RunSceneScale(config, data.poses);
  const std::string unit = scale.Known() ? "m" : "units";
  (*info)["coordinates"] = {
      {"source", std::string(CoordinateSourceName(options.source))},
      {"train_median_error_" + unit,
       scale.Known() ? scale.ToMetres(report.train_error_m) : report.train_error_m},
      {"test_median_error_" + unit, scale.Known() ? scale.ToMetres(test_error) : test_error},
      {"target_seconds", report.target_seconds},
      {"seconds", report.summary.seconds},
      {"epochs", report.summary.epochs.size()}};
  (*info)["pnp_failures"] = failures;
  (*info)["seconds"] = report.summary.seconds + report.target_seconds;
  regressor.Save(context.Output(kBaselineModel));
  return AnyRegressor(std::move(regressor));
}

Stage BaselineStage(const RunConfig& config, const SharedImages& images) {
  const TrainOptions training = BaselineTraining(config);
  const bool given = !config.model.baseline.empty();
  Stage stage;
  stage.name = "baseline";
  stage.settings = {{"given", config.model.baseline.string()},
                    {"model", ModelJson(config)},
                    {"training", TrainingJson(training)}};
  AddDatasetInputs(config, &stage);
  if (given) stage.inputs.push_back(config.model.baseline);
  stage.outputs = {PredictionsFile(kBaselineLabel), "finetune/baseline.json"};
  if (!given) stage.outputs.push_back(kBaselineModel);
  const bool map_kind = MapKind(config);
  if (map_kind) {
    AddConfigSettings(config,
                      {"model.coordinate_epochs",
                       "model.coordinate_batch_size",
                       "model.coordinate_learning_rate",
                       "model.coordinate_refine_epochs",
                       "model.coordinate_refine_learning_rate",
                       "model.refine_frames"},
                      &stage.settings);
    stage.settings["regressor"] = "map-relative";
    // Like finetune.adapt: a setting only where it changes what the stage
    // writes, so the stages finished before the field stay finished.
    if (config.model.pose != PoseChoice::kHead) {
      AddConfigSettings(config, {"model.pose"}, &stage.settings);
    }
    stage.outputs.push_back(kMapStore);
    if (!given) {
      stage.inputs.push_back(HeadPath(config));
      AddSplatInputs(config, &stage);  // the coordinate targets: the splat's depth at the camera
      stage.outputs.push_back(PredictionsFile(kPnpLabel));
    }
  }
  stage.run = [config, images, training, given, map_kind](const StageContext& context) {
    const ModelOptions& model = config.model.network;
    Json info = {{"label", kBaselineLabel},
                 {"strategy", "baseline"},
                 {"given", given},
                 {"regressor", std::string(RegressorKindName(config.model.kind))}};
    std::optional<AnyRegressor> regressor;
    MapStore store;
    if (given) {
      regressor.emplace(AnyRegressor::Load(config.model.baseline, config.model.kind));
      spdlog::info("baseline: {} (given)", config.model.baseline.string());
      if (map_kind) {
        store =
            ComputeMapStore(*regressor->map(), images.get(), config.model.training.threads, &info);
      }
    } else if (map_kind) {
      regressor.emplace(TrainMapBaseline(config, images.get(), context, &store, &info));
    } else {
      model.Check();
      training.Check();
      const DatasetImages& data = images->Train(model.input_width, model.input_height);
      PoseRegressor image = PoseRegressor::Create(model, data.poses, training.seed);
      spdlog::info(
          "baseline: training on {} real frames for {} epochs", data.size(), training.epochs);
      const TrainSummary summary = image.Train(data.images, data.poses, training);
      image.Save(context.Output(kBaselineModel));
      regressor.emplace(std::move(image));
      info["real_frames"] = data.size();
      info["training"] = SummaryJson(summary);
      info["seconds"] = summary.seconds;
    }
    if (map_kind) {
      // The head's poses from the stored test maps: no map computed again.
      const MapRegressor& map = *regressor->map();
      const DatasetImages& test = images->Test(regressor->input_width(), regressor->input_height());
      const MapPredictions predictions =
          map.PredictFromMaps(store.test.maps, store.test.starts, config.model.training.threads);
      WritePredictions(context.Output(PredictionsFile(kBaselineLabel)),
                       test,
                       predictions.Reported(config.model.pose));
      info["pose"] = PoseJson(config.model.pose, predictions);
      WriteMapStore(context.Output(kMapStore), store);
    } else {
      PredictTest(
          config, images.get(), *regressor, context.Output(PredictionsFile(kBaselineLabel)));
    }
    WriteFileAtomic(context.Output("finetune/baseline.json"), info.dump(2) + "\n");
  };
  return stage;
}

Stage ZeroShotStage(const RunConfig& config, const SharedImages& images) {
  const ModelOptions model = config.model.network;
  TrainOptions training = BaselineTraining(config);
  if (config.model.fold_epochs > 0) training.epochs = config.model.fold_epochs;
  const OutOfFoldOptions folds = config.model.folds;
  Stage stage;
  stage.name = "zero_shot";
  stage.settings = {{"model", ModelJson(config)}, {"training", TrainingJson(training)}};
  AddConfigSettings(config, {"model.folds", "model.fold_block"}, &stage.settings);
  AddDatasetInputs(config, &stage);
  stage.outputs = {kZeroShot};
  stage.run = [images, model, training, folds](const StageContext& context) {
    folds.Check();
    const DatasetImages& data = images->Train(model.input_width, model.input_height);
    spdlog::info("zero_shot: {} models, each trained on {} of {} folds",
                 folds.folds,
                 folds.folds - 1,
                 folds.folds);
    const std::vector<Pose> predicted =
        PredictOutOfFold(data.images, data.poses, model, training, folds);
    WritePredictions(context.Output(kZeroShot), data, predicted);
  };
  return stage;
}

// Map-relative zero-shot difficulty (DESIGN §7): the pretrained head's
// predictions for the training frames, through the baseline's coordinate maps.
Stage MapZeroShotStage(const RunConfig& config, const SharedImages& images) {
  Stage stage;
  stage.name = "zero_shot";
  stage.settings = {{"model", ModelJson(config)}, {"source", "pretrained head"}};
  stage.inputs = {BaselinePath(config), config.train};
  stage.outputs = {kZeroShot};
  stage.run = [config, images](const StageContext& context) {
    const AnyRegressor regressor = AnyRegressor::Load(BaselinePath(config), config.model.kind);
    const DatasetImages& data = images->Train(regressor.input_width(), regressor.input_height());
    spdlog::info("zero_shot: the pretrained head on the {} training frames", data.size());
    WritePredictions(context.Output(kZeroShot),
                     data,
                     regressor.Predict(data.images, config.model.training.threads));
  };
  return stage;
}

// The render sets align matches to the real frames: every strategy's and
// oracle-splat's. The oracle (ground-truth renders) stays unaligned, as the
// demo's oracle always was: its renders have the true appearance without the
// camera effects, and aligning them would change what its figure means.
std::vector<std::string> AlignedSets(const RunConfig& config) {
  std::vector<std::string> sets;
  for (const std::string& name : config.RenderedSets()) {
    if (name != kOracleArm) sets.push_back(name);
  }
  return sets;
}

Stage AlignStage(const RunConfig& config) {
  const std::vector<std::string> strategies = AlignedSets(config);
  Stage stage;
  stage.name = "align";
  Json names = Json::array();
  for (const std::string& name : strategies) names.push_back(name);
  AddConfigSettings(config, {"align.method"}, &stage.settings);
  stage.settings["strategies"] = names;
  AddConfigSettings(config, {"align.max_pairs", "score.lambda", "seed"}, &stage.settings);
  AddSplitSettings(config, &stage.settings);
  stage.inputs = {config.work / "renders", config.train};
  if (!config.align.model.empty()) stage.inputs.push_back(config.align.model);
  if (config.align.method == AlignMethod::kLearned) AddSplatInputs(config, &stage);
  stage.outputs = {kAligned};
  stage.run = [config, strategies](const StageContext& context) {
    AlignOptions options = config.align;
    options.splat = config.splat;
    options.splat_from_world = config.splat_from_world;
    options.drop_invalid = config.drop_invalid;
    options.camera = context.Work("camera.json");
    options.lambda = config.score.lambda;
    options.learned.seed = config.seed;
    options.Check();
    const Dataset real = ReadDataset(config.train, TrainSplit(config));
    CreateDirectories(context.Output(kAligned));
    for (const std::string& name : strategies) {
      const AlignSummary summary =
          AlignRenderFolder(context.Work("renders/" + name),
                            real,
                            context.Output(fmt::format("{}/{}", kAligned, name)),
                            options);
      spdlog::info("align {}: {}", name, summary.Report());
    }
  };
  return stage;
}

std::string FractionText(double value) { return fmt::format("{:g}", value); }

// The first K synthetic frames of a strategy's selection, by rank, from `folder`.
DatasetImages RankedSynthetic(
    const fs::path& selected_csv, const fs::path& folder, size_t k, int width, int height) {
  const ScoreTable selected = ReadScoreTable(selected_csv);
  k = std::min(k, selected.size());
  const DatasetImages all = LoadDatasetImages(folder, DatasetOptions{}, width, height);
  std::unordered_map<std::string, int> row_of;
  for (size_t i = 0; i < all.size(); ++i) row_of.emplace(all.names[i], static_cast<int>(i));
  DatasetImages ranked;
  std::vector<int> rows;
  for (size_t r = 0; r < k; ++r) {
    const auto found = row_of.find(selected.names[r]);
    PC_CHECK_INPUT(found != row_of.end(),
                   "{}: no render of selected pose '{}'",
                   folder.string(),
                   selected.names[r]);
    rows.push_back(found->second);
    ranked.names.push_back(selected.names[r]);
    ranked.poses.push_back(all.poses[static_cast<size_t>(found->second)]);
  }
  ranked.images = all.images.Subset(rows);
  return ranked;
}

// MapRegressor::Adapt with AdaptMode::kHead, its real frames' maps and
// start poses taken from the baseline's store (`stored`, in real's order):
// only the synthetic frames' maps are computed, as FinetuneHead would
// compute them after the real frames'. The same bytes as Adapt.
AdaptSummary FinetuneOnStoredMaps(MapRegressor& regressor,
                                  StoredMaps stored,
                                  const TargetFrames& real,
                                  const TargetFrames& synthetic,
                                  const TrainOptions& head) {
  head.Check();
  const Stopwatch stopwatch;
  PC_CHECK_INPUT(stored.size() == real.poses.size(),
                 "{} stored maps for {} real frames",
                 stored.size(),
                 real.poses.size());
  PC_ASSERT(synthetic.images.size() == synthetic.poses.size(),
            "{} synthetic images, {} poses",
            synthetic.images.size(),
            synthetic.poses.size());
  std::vector<CoordinateMap> maps = std::move(stored.maps);
  std::vector<PnpResult> starts = std::move(stored.starts);
  std::vector<Pose> poses = real.poses;
  if (synthetic.images.size() > 0) {
    const std::vector<CoordinateMap> rendered =
        regressor.PredictCoordinatesAfter(real.images, synthetic.images, head.threads);
    const std::vector<PnpResult> rendered_starts = regressor.StartPoses(rendered, head.threads);
    maps.insert(maps.end(), rendered.begin(), rendered.end());
    starts.insert(starts.end(), rendered_starts.begin(), rendered_starts.end());
    poses.insert(poses.end(), synthetic.poses.begin(), synthetic.poses.end());
  }
  const double map_seconds = stopwatch.Seconds();
  AdaptSummary summary;
  summary.mode = AdaptMode::kHead;
  summary.head = regressor.FinetuneHeadOnMaps(maps, starts, poses, head);
  summary.head.feature_seconds += map_seconds;
  summary.head.seconds += map_seconds;
  summary.seconds = stopwatch.Seconds();
  spdlog::info(
      "finetune: the {} real frames' maps read from {}; {} synthetic frames' computed ({:.1f} s)",
      real.poses.size(),
      kMapStore,
      synthetic.images.size(),
      map_seconds);
  return summary;
}

Stage FinetuneStage(const RunConfig& config, const FinetuneArm& arm, const SharedImages& shared) {
  const TrainOptions training = FinetuneTraining(config);
  const std::string strategy = arm.source;  // a strategy's name, or an oracle's
  const bool synthetic = arm.source != StrategyName(Strategy::kNone);
  const std::string folder = fmt::format("{}/{}", arm.aligned ? kAligned : "renders", strategy);
  const std::string align_method(AlignMethodName(config.align.method));
  Stage stage;
  stage.name = "finetune-" + arm.label;
  stage.settings = {{"strategy", strategy},
                    {"aligned", arm.aligned},
                    {"align", arm.aligned ? align_method : "none"},
                    {"budget", arm.budget}};
  AddConfigSettings(config, {"select.k"}, &stage.settings);
  stage.settings["real_fraction"] = arm.real_fraction;
  stage.settings["training"] = TrainingJson(training);
  const bool map_kind = MapKind(config);
  const AdaptMode adapt = config.finetune.adapt;
  // The mode is a setting where it reaches the maps; head is what every
  // fine-tune did before the field, so its settings (and finished stages) stay.
  if (map_kind && adapt != AdaptMode::kHead) {
    AddConfigSettings(config, {"finetune.adapt"}, &stage.settings);
  }
  if (map_kind && config.model.pose != PoseChoice::kHead) {
    AddConfigSettings(config, {"model.pose"}, &stage.settings);
  }
  stage.inputs = {BaselinePath(config)};
  AddDatasetInputs(config, &stage);
  if (synthetic) {
    stage.inputs.push_back(config.work / fmt::format("selected/{}.csv", strategy));
    stage.inputs.push_back(config.work / folder);
  }
  // frames and map: the targets are the splat's depth at the frames' poses.
  if (adapt != AdaptMode::kHead) AddSplatInputs(config, &stage);
  // head: the real frames' maps are the baseline's, stored by its stage.
  const bool stored_maps = map_kind && adapt == AdaptMode::kHead;
  if (stored_maps) stage.inputs.push_back(config.work / kMapStore);
  const std::string model_file = fmt::format("models/{}.pt", arm.label);
  const std::string info_file = fmt::format("finetune/{}.json", arm.label);
  stage.outputs = {model_file, PredictionsFile(arm.label), info_file};
  if (map_kind) stage.outputs.push_back(PredictionsFile(PnpLabel(arm.label)));
  stage.run = [config,
               shared,
               arm,
               training,
               strategy,
               synthetic,
               folder,
               align_method,
               model_file,
               info_file,
               stored_maps](const StageContext& context) {
    training.Check();
    AnyRegressor regressor = AnyRegressor::Load(BaselinePath(config), config.model.kind);
    const int width = regressor.input_width();
    const int height = regressor.input_height();
    const DatasetImages& real = shared->Train(width, height);
    const std::vector<int> subset = RealSubset(real.size(), arm.real_fraction, config.seed);
    ImageCache images = real.images.Subset(subset);
    std::vector<Pose> poses;
    for (const int i : subset) poses.push_back(real.poses[static_cast<size_t>(i)]);
    TargetFrames real_frames{std::move(images), std::move(poses), {}, {}};
    TargetFrames synthetic_set;
    size_t k = 0;
    if (synthetic) {
      k = config.BudgetSize(arm.budget, real.size());
      DatasetImages renders =
          RankedSynthetic(context.Work(fmt::format("selected/{}.csv", strategy)),
                          context.Work(folder),
                          k,
                          width,
                          height);
      // Named by their folder: a render never takes a real frame's name.
      renders.QualifyNames(folder);
      synthetic_set.images = std::move(renders.images);
      synthetic_set.poses = std::move(renders.poses);
    }
    const size_t synthetic_frames = synthetic_set.images.size();
    MapAdaptOptions adapt_options;
    adapt_options.mode = config.finetune.adapt;
    double target_seconds = 0;
    if (MapRegressor* map = regressor.map(); map != nullptr) {
      const AdaptTargetsNeeded needed = AdaptTargets(adapt_options.mode, map->info());
      if (needed.any()) {
        const Stopwatch targets_watch;
        const GaussianScene splat = ReadSplat(config);
        const Similarity splat_from_world = SplatFromWorld(config);
        const Intrinsics& camera = map->info().camera;
        AddSplatTargets(splat,
                        splat_from_world,
                        camera,
                        training.threads,
                        needed.coarse,
                        needed.fine,
                        &synthetic_set);
        AddSplatTargets(
            splat, splat_from_world, camera, training.threads, needed.coarse, false, &real_frames);
        target_seconds = targets_watch.Seconds();
        spdlog::info("finetune {}: the splat's depth at {} frames ({:.1f} s)",
                     arm.label,
                     synthetic_frames + (needed.coarse ? real_frames.poses.size() : 0),
                     target_seconds);
      }
    }
    spdlog::info("finetune {}: {} real + {} synthetic frames, {} epochs (adapt {})",
                 arm.label,
                 subset.size(),
                 synthetic_frames,
                 training.epochs,
                 AdaptModeName(adapt_options.mode));
    std::optional<MapStore> store;
    std::vector<std::string> real_names;
    for (const int i : subset) real_names.push_back(real.names[static_cast<size_t>(i)]);
    if (stored_maps) store = ReadMapStore(context.Work(kMapStore));
    const AdaptSummary adapted =
        store ? FinetuneOnStoredMaps(*regressor.map(),
                                     store->train.Select(real_names, kMapStore),
                                     real_frames,
                                     synthetic_set,
                                     training)
              : regressor.Adapt(real_frames,
                                synthetic_set,
                                adapt_options,
                                training,
                                BaselinePath(config).string());
    const TrainSummary& summary = adapted.head;
    regressor.Save(context.Output(model_file));
    Json pnp = Json();
    Json pose = Json();
    if (MapRegressor* map = regressor.map(); map != nullptr) {
      const DatasetImages& test = shared->Test(width, height);
      // head: the stored test maps (the baseline's, as the arm's are);
      // frames and map: the arm's own, computed once for both rows.
      const MapPredictions predictions =
          store ? map->PredictFromMaps(store->test.Select(test.names, kMapStore).maps,
                                       store->test.Select(test.names, kMapStore).starts,
                                       training.threads)
                : map->PredictBoth(test.images, training.threads);
      WritePredictions(context.Output(PredictionsFile(arm.label)),
                       test,
                       predictions.Reported(config.model.pose));
      WritePredictions(context.Output(PredictionsFile(PnpLabel(arm.label))), test, predictions.pnp);
      pnp = {{"label", PnpLabel(arm.label)}, {"failures", predictions.pnp_failures}};
      pose = PoseJson(config.model.pose, predictions);
    } else {
      PredictTest(config, shared.get(), regressor, context.Output(PredictionsFile(arm.label)));
    }
    Json info = {{"label", arm.label},
                 {"strategy", strategy},
                 {"align", arm.aligned && synthetic ? align_method : "none"},
                 {"budget", synthetic ? Json(arm.budget) : Json()},
                 {"k", synthetic_frames},
                 {"k_asked", k},
                 {"real_fraction", arm.real_fraction},
                 {"real_frames", subset.size()},
                 {"synthetic_frames", synthetic_frames},
                 {"seconds", summary.seconds},
                 {"training", SummaryJson(summary)}};
    if (regressor.map() != nullptr) {
      info["adapt"] = {{"mode", std::string(AdaptModeName(adapted.mode))},
                       {"target_seconds", target_seconds},
                       {"coordinate_seconds", adapted.coordinates.seconds},
                       {"frames_added", adapted.frames_added},
                       {"refinement_frames", adapted.refinement_frames},
                       {"refine_frames_seconds", adapted.refine_frames_seconds},
                       {"seconds", adapted.seconds + target_seconds}};
      info["pnp"] = pnp;
      info["pose"] = pose;
    }
    WriteFileAtomic(context.Output(info_file), info.dump(2) + "\n");
  };
  return stage;
}

}  // namespace

TrainOptions FinetuneTraining(const RunConfig& config) {
  TrainOptions options = config.finetune.training;
  options.seed = config.seed;
  options.threads = config.model.training.threads;
  return options;
}

std::vector<int> RealSubset(size_t count, double fraction, uint64_t seed) {
  const size_t keep = std::clamp<size_t>(
      static_cast<size_t>(std::llround(fraction * static_cast<double>(count))), 1, count);
  std::vector<int> rows;
  if (keep == count) {
    for (size_t i = 0; i < count; ++i) rows.push_back(static_cast<int>(i));
    return rows;
  }
  // A stream of its own, so the subset does not follow the random strategy's draw.
  for (const size_t row : SelectRandom(count, keep, seed ^ 0x7265616c66726163ULL)) {
    rows.push_back(static_cast<int>(row));
  }
  std::sort(rows.begin(), rows.end());
  return rows;
}

std::vector<FinetuneArm> FinetuneArms(const RunConfig& config) {
  const bool several_budgets = config.finetune.budgets.size() > 1;
  const bool several_fractions = config.finetune.real_fractions.size() > 1;
  const bool raw = config.finetune.raw && config.align.method != AlignMethod::kNone;
  std::vector<FinetuneArm> arms;
  for (const Strategy strategy : config.select.strategies) {
    const bool synthetic = strategy != Strategy::kNone;
    for (const double fraction : config.finetune.real_fractions) {
      const std::string real = several_fractions ? "-real" + FractionText(fraction) : "";
      const std::string name(StrategyName(strategy));
      if (!synthetic) {
        arms.push_back({name + real, strategy, name, false, 0.0, fraction});
        continue;
      }
      for (const double budget : config.finetune.budgets) {
        const std::string k = several_budgets ? "-k" + FractionText(budget) : "";
        for (const bool aligned : raw ? std::vector<bool>{true, false} : std::vector<bool>{true}) {
          const std::string label = name + (aligned ? "" : "-raw") + k + real;
          arms.push_back({label, strategy, name, aligned, budget, fraction});
        }
      }
    }
  }
  // The oracles: every test pose (up to the largest budget's K), once per real fraction.
  for (const std::string& oracle : config.OracleArms()) {
    for (const double fraction : config.finetune.real_fractions) {
      const std::string real = several_fractions ? "-real" + FractionText(fraction) : "";
      const bool aligns = oracle != kOracleArm;
      for (const bool aligned :
           aligns&& raw ? std::vector<bool>{true, false} : std::vector<bool>{aligns}) {
        arms.push_back({oracle + (aligns && !aligned ? "-raw" : "") + real,
                        Strategy::kNone,
                        oracle,
                        aligned,
                        config.LargestBudget(),
                        fraction});
      }
    }
  }
  return arms;
}

RunHooks RegressorHooks(const RunConfig& config) {
  RunHooks hooks;
  if (!config.model.enabled) return hooks;
  config.Check();
  const auto images = std::make_shared<RealImages>(config);
  hooks.early_stages.push_back(BaselineStage(config, images));
  if (config.predictions.empty() && config.model.zero_shot) {
    hooks.early_stages.push_back(MapKind(config) ? MapZeroShotStage(config, images)
                                                 : ZeroShotStage(config, images));
    hooks.train_predictions = kZeroShot;
  }
  if (!AlignedSets(config).empty()) hooks.extra_stages.push_back(AlignStage(config));
  hooks.extra_predictions[kBaselineLabel] = PredictionsFile(kBaselineLabel);
  if (MapKind(config) && config.model.baseline.empty()) {
    hooks.extra_predictions[kPnpLabel] = PredictionsFile(kPnpLabel);
  }
  for (const FinetuneArm& arm : FinetuneArms(config)) {
    hooks.extra_stages.push_back(FinetuneStage(config, arm, images));
    hooks.extra_predictions[arm.label] = PredictionsFile(arm.label);
    if (MapKind(config)) {
      hooks.extra_predictions[PnpLabel(arm.label)] = PredictionsFile(PnpLabel(arm.label));
    }
  }
  return hooks;
}

PipelineSummary RunExperiment(const RunConfig& given, const PipelineOptions& options) {
  // The regressor's stages read the splat the reconstruct stage writes.
  const RunConfig config = given.WithReconstruction();
  return RunPipeline(config, options, RegressorHooks(config));
}

}  // namespace posecompass
