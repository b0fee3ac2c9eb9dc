#include "posecompass/regressor/map_relative/map_regressor.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>

#include "posecompass/pnp/pnp.h"
#include "posecompass/regressor/common/torch_training.h"
#include "posecompass/regressor/map_relative/coordinate_source.h"
#include "posecompass/regressor/map_relative/frame_refiner.h"
#include "posecompass/regressor/map_relative/map_network.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/progress.h"
#include "posecompass/util/statistics.h"
#include "posecompass/util/stopwatch.h"

namespace posecompass {

namespace fs = std::filesystem;
namespace F = torch::nn::functional;

namespace {

constexpr const char* kMetadataKey = "posecompass_regressor";
constexpr const char* kFormatName = "posecompass-regressor";
constexpr int kMapBatch = 64;
// A cell is an inlier of its pose when its point lies within this angle of its ray.
constexpr double kInlierDegrees = 3.0;
constexpr double kDistanceWeight = 0.1;

nlohmann::json HeadJson(const MapHeadOptions& options) {
  return {{"cols", options.cols},
          {"rows", options.rows},
          {"width", options.width},
          {"layers", options.layers},
          {"heads", options.heads},
          {"solver_iterations", options.solver_iterations},
          {"rounds", std::string(HeadRoundsName(options.rounds))}};
}

MapHeadOptions ParseHeadJson(const nlohmann::json& json) {
  MapHeadOptions options;
  options.cols = json.at("cols").get<int>();
  options.rows = json.at("rows").get<int>();
  options.width = json.at("width").get<int>();
  options.layers = json.at("layers").get<int>();
  options.heads = json.at("heads").get<int>();
  options.solver_iterations = json.at("solver_iterations").get<int>();
  // Heads written before the field solved their rounds by line distance.
  options.rounds = json.contains("rounds")
                       ? ParseHeadRounds(json.at("rounds").get<std::string>(), "head rounds")
                       : HeadRounds::kLine;
  return options;
}

// The archive and its metadata json; throws InputError naming the file.
std::pair<std::unique_ptr<torch::serialize::InputArchive>, nlohmann::json> ReadArchive(
    const fs::path& path) {
  const std::string bytes = ReadTextFile(path);
  auto archive = std::make_unique<torch::serialize::InputArchive>();
  try {
    std::istringstream stream(bytes);
    archive->load_from(stream, torch::kCPU);
  } catch (const c10::Error&) {
    ThrowInputError("{}: not a PoseCompass regressor model (not a torch archive)", path.string());
  }
  c10::IValue metadata;
  PC_CHECK_INPUT(archive->try_read(kMetadataKey, metadata) && metadata.isString(),
                 "{}: a torch file but not a PoseCompass regressor model (no {} metadata)",
                 path.string(),
                 kMetadataKey);
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(metadata.toStringRef());
  } catch (const nlohmann::json::exception& e) {
    ThrowInputError("{}: bad model metadata ({})", path.string(), e.what());
  }
  PC_CHECK_INPUT(json.value("format", "") == kFormatName,
                 "{}: not a PoseCompass regressor model",
                 path.string());
  PC_CHECK_INPUT(json.contains("kind") && json["kind"].is_string(),
                 "{}: the model names no kind (written by an older PoseCompass? retrain it)",
                 path.string());
  return {std::move(archive), json};
}

void RequireKind(const nlohmann::json& json, const fs::path& path, const std::string& wanted) {
  const std::string kind = json["kind"].get<std::string>();
  PC_CHECK_INPUT(kind == wanted,
                 "{}: a model of kind '{}', not '{}' (pass --regressor {})",
                 path.string(),
                 kind,
                 wanted,
                 kind == "map-head" ? "map-relative and this file as --head" : kind);
}

// Normalised translations [B, 3] and rotations [B, 3, 3] of poses.
std::pair<torch::Tensor, torch::Tensor> PoseTargets(const std::vector<const Pose*>& poses,
                                                    const std::vector<MapFrame>& frames) {
  const int64_t n = static_cast<int64_t>(poses.size());
  torch::Tensor translation = torch::empty({n, 3}, torch::kFloat32);
  torch::Tensor rotation = torch::empty({n, 3, 3}, torch::kFloat32);
  auto t = translation.accessor<float, 2>();
  auto r = rotation.accessor<float, 3>();
  for (int64_t i = 0; i < n; ++i) {
    const Pose& pose = *poses[static_cast<size_t>(i)];
    const MapFrame& frame = frames[static_cast<size_t>(i)];
    const Eigen::Vector3d normalised = (pose.translation - frame.mean_t) / frame.sigma_t;
    const Eigen::Matrix3d matrix = pose.RotationMatrix();
    for (int k = 0; k < 3; ++k) {
      t[i][k] = static_cast<float>(normalised[k]);
      for (int j = 0; j < 3; ++j) r[i][k][j] = static_cast<float>(matrix(k, j));
    }
  }
  return {translation, rotation};
}

// The head's training loss: today's pose loss, plus per cell the inlier
// (binary cross-entropy of the weight's logit against "the point lies within
// kInlierDegrees of the true ray") and distance (L1 to the true distance,
// on inliers) terms that teach the geometric pooling what to trust.
torch::Tensor HeadLoss(const internal::HeadOutput& output,
                       const torch::Tensor& translation,
                       const torch::Tensor& rotation) {
  const internal::PoseLoss pose = internal::ComputePoseLoss(output.pose, translation, rotation);
  const torch::Tensor offset = output.points - translation.unsqueeze(1);
  const torch::Tensor distance = offset.norm(2, 2, true);
  const torch::Tensor world_rays = output.rays.matmul(rotation.transpose(1, 2));
  const torch::Tensor cosine = (world_rays * offset).sum(2, true) / (distance + 1e-8);
  const torch::Tensor inlier =
      (cosine > std::cos(kInlierDegrees * std::numbers::pi / 180.0)).to(torch::kFloat32);
  const torch::Tensor valid = output.valid;
  const torch::Tensor count = valid.sum().clamp_min(1.0);
  const torch::Tensor bce =
      F::binary_cross_entropy_with_logits(
          output.inlier_logit,
          inlier,
          F::BinaryCrossEntropyWithLogitsFuncOptions().weight(valid).reduction(torch::kSum)) /
      count;
  const torch::Tensor mask = valid * inlier;
  const torch::Tensor l1 =
      ((output.distance - distance).abs() * mask).sum() / mask.sum().clamp_min(1.0);
  return pose.total + bce + kDistanceWeight * l1;
}

Pose PoseFromOutput(const torch::TensorAccessor<double, 1>& out,
                    const Eigen::Matrix3d& rotation,
                    const MapFrame& frame) {
  Pose pose;
  pose.rotation = Eigen::Quaterniond(rotation).normalized();
  pose.translation = frame.mean_t + frame.sigma_t * Eigen::Vector3d(out[0], out[1], out[2]);
  return pose;
}

std::vector<Pose> DecodePoses(const torch::Tensor& output, const std::vector<MapFrame>& frames) {
  using torch::indexing::Slice;
  const torch::Tensor out64 = output.to(torch::kFloat64);
  const torch::Tensor rotation = internal::RotationFrom6d(out64.index({Slice(), Slice(3, 9)}));
  const auto out = out64.accessor<double, 2>();
  const auto rot = rotation.accessor<double, 3>();
  std::vector<Pose> poses;
  for (int64_t i = 0; i < out64.size(0); ++i) {
    Eigen::Matrix3d matrix;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) matrix(r, c) = rot[i][r][c];
    }
    poses.push_back(PoseFromOutput(out[i], matrix, frames[static_cast<size_t>(i)]));
  }
  return poses;
}

}  // namespace

// ---- options ---------------------------------------------------------------

MapFrame MapFrame::FromPoses(const std::vector<Pose>& training_poses) {
  PC_CHECK_INPUT(!training_poses.empty(), "no training poses (empty dataset?)");
  MapFrame frame;
  frame.sigma_t = ComputeSigmaT(training_poses);
  PC_CHECK_INPUT(frame.sigma_t > 0,
                 "the training poses need at least two distinct centres (sigma_t = 0)");
  frame.mean_t = MeanPose(training_poses).translation;
  return frame;
}

void MapHeadOptions::Check() const {
  PC_CHECK_INPUT(cols >= 2 && rows >= 2 && cols <= 512 && rows <= 512,
                 "head grid {}x{}: each side must be in [2, 512] cells",
                 cols,
                 rows);
  PC_CHECK_INPUT(width >= 4 && width <= 1024, "head width {} must be in [4, 1024]", width);
  PC_CHECK_INPUT(heads >= 1 && width % heads == 0,
                 "head width {} must be a multiple of heads {}",
                 width,
                 heads);
  PC_CHECK_INPUT(layers >= 0 && layers <= 32, "head layers {} must be in [0, 32]", layers);
  PC_CHECK_INPUT(solver_iterations >= 0 && solver_iterations <= 50,
                 "head solver iterations {} must be in [0, 50]",
                 solver_iterations);
}

std::string_view HeadRoundsName(HeadRounds rounds) {
  return rounds == HeadRounds::kLine ? "line" : "angle";
}

HeadRounds ParseHeadRounds(std::string_view name, std::string_view where) {
  if (name == "line") return HeadRounds::kLine;
  if (name == "angle") return HeadRounds::kAngle;
  ThrowInputError("{}: unknown head rounds '{}' (expected angle or line)", where, name);
}

double MapHeadOptions::FlopsPerSample() const {
  const double tokens = std::ceil(cols / 2.0) * std::ceil(rows / 2.0);
  const double w = width;
  const double per_layer = tokens * (4 * w * w + 2 * 2 * w * w)  // projections, feed-forward
                           + 2 * tokens * tokens * w;            // scores and weighted sums
  const double cells = 4 * tokens;
  const double solver =
      (solver_iterations + 1) * cells * 60.0;  // per cell ~60 multiply-adds a round
  return 2.0 * (tokens * 28 * w + layers * per_layer + tokens * w * 8 + solver);
}

std::pair<int, int> MapInputFor(const MapHeadOptions& head, const Intrinsics& camera) {
  camera.Check("camera");
  const double aspect = static_cast<double>(camera.width) / camera.height;
  const auto aspect_error = [&](int cols, int rows) {
    return std::abs(static_cast<double>(cols) / rows / aspect - 1.0);
  };
  if (aspect_error(head.cols, head.rows) <= kAspectTolerance) {
    return {head.cols * kMapCell, head.rows * kMapCell};
  }
  // Of the grids within the tolerance of the camera's aspect, the one whose
  // cell count is nearest the head's (a smaller on a tie); none within it:
  // the nearest aspect.
  const double cells = static_cast<double>(head.cols) * head.rows;
  const int most_rows = 2 * static_cast<int>(std::ceil(std::sqrt(cells / aspect))) + 2;
  int best_cols = 0;
  int best_rows = 0;
  double best_key = std::numeric_limits<double>::infinity();
  for (int rows = 2; rows <= most_rows; ++rows) {
    const int cols = std::max(2, static_cast<int>(std::lround(rows * aspect)));
    const double error = aspect_error(cols, rows);
    const double count_gap = std::abs(cols * rows - cells);
    const double key = error <= kAspectTolerance ? count_gap : 1e12 * (1.0 + error);
    if (key < best_key) {
      best_key = key;
      best_cols = cols;
      best_rows = rows;
    }
  }
  return {best_cols * kMapCell, best_rows * kMapCell};
}

void SceneCoordinateOptions::Check() const {
  PC_CHECK_INPUT(input_width >= 16 && input_height >= 16 && input_width <= 4096 &&
                     input_height <= 4096 && input_width % kMapCell == 0 &&
                     input_height % kMapCell == 0,
                 "coordinate network input {}x{}: each side must be a multiple of {} in [16, 4096]",
                 input_width,
                 input_height,
                 kMapCell);
  PC_CHECK_INPUT(
      width >= 8 && width <= 1024, "coordinate network width {} must be in [8, 1024]", width);
  frame_refine.Check();
  PC_CHECK_INPUT(source == CoordinateSource::kNetwork || !frame_refine.enabled(),
                 "the frame refinement is for the coordinate network, not the patch index");
}

void HeadPretrainOptions::Check() const {
  PC_CHECK_INPUT(steps >= 1, "pretraining steps {} must be at least 1", steps);
  PC_CHECK_INPUT(batch_size >= 1, "pretraining batch size {} must be at least 1", batch_size);
  PC_CHECK_INPUT(
      samples_per_scene >= 1, "samples per scene {} must be at least 1", samples_per_scene);
  PC_CHECK_INPUT(std::isfinite(learning_rate) && learning_rate > 0,
                 "learning rate {} must be positive",
                 learning_rate);
  PC_CHECK_INPUT(validation_scenes >= 1 && validation_samples_per_scene >= 1,
                 "validation needs at least one scene and one sample per scene");
  PC_CHECK_INPUT(validate_every >= 1, "validate-every {} must be at least 1", validate_every);
  PC_CHECK_INPUT(threads >= 0, "threads {} must be non-negative (0 = all cores)", threads);
  PC_CHECK_INPUT(!kinds.empty(), "pretraining needs at least one kind of scene");
  PC_CHECK_INPUT((validation_cols == 0 && validation_rows == 0) ||
                     (validation_cols >= 2 && validation_rows >= 2 && validation_cols <= 512 &&
                      validation_rows <= 512),
                 "held-out grid {}x{}: each side must be in [2, 512] (or both 0: the head's)",
                 validation_cols,
                 validation_rows);
}

// ---- the head --------------------------------------------------------------

struct MapPoseHeadModel::Impl {
  MapHeadOptions options;
  internal::MapPoseHead net{nullptr};
};

MapPoseHeadModel::MapPoseHeadModel(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MapPoseHeadModel::MapPoseHeadModel(MapPoseHeadModel&&) noexcept = default;
MapPoseHeadModel& MapPoseHeadModel::operator=(MapPoseHeadModel&&) noexcept = default;
MapPoseHeadModel::~MapPoseHeadModel() = default;

const MapHeadOptions& MapPoseHeadModel::options() const { return impl_->options; }

void MapPoseHeadModel::SetRounds(HeadRounds rounds) {
  impl_->options.rounds = rounds;
  impl_->net->set_rounds(rounds);
}

MapPoseHeadModel MapPoseHeadModel::Create(const MapHeadOptions& options, uint64_t seed) {
  options.Check();
  const internal::ScopedTorchSeed scoped_seed(seed);
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->net = internal::MapPoseHead(options);
  return MapPoseHeadModel(std::move(impl));
}

MapPoseHeadModel MapPoseHeadModel::Clone() const {
  auto impl = std::make_unique<Impl>();
  impl->options = impl_->options;
  impl->net = std::dynamic_pointer_cast<internal::MapPoseHeadImpl>(impl_->net->clone());
  return MapPoseHeadModel(std::move(impl));
}

namespace {

void WriteHead(const internal::MapPoseHead& net, torch::serialize::OutputArchive& archive) {
  torch::serialize::OutputArchive head;
  net->save(head);
  archive.write("head", head);
}

internal::MapPoseHead ReadHead(torch::serialize::InputArchive& archive,
                               const MapHeadOptions& options,
                               const fs::path& path) {
  internal::MapPoseHead net(options);
  try {
    torch::serialize::InputArchive head;
    archive.read("head", head);
    net->load(head);
  } catch (const c10::Error& e) {
    ThrowInputError("{}: the head's weights do not fit its network ({})",
                    path.string(),
                    e.what_without_backtrace());
  }
  return net;
}

std::string SaveArchive(torch::serialize::OutputArchive& archive) {
  std::ostringstream stream;
  archive.save_to(stream);
  return stream.str();
}

}  // namespace

void MapPoseHeadModel::Save(const fs::path& path) const {
  torch::serialize::OutputArchive archive;
  nlohmann::json json = {{"format", kFormatName}, {"version", 2}, {"kind", "map-head"}};
  json["head"] = HeadJson(impl_->options);
  archive.write(kMetadataKey, c10::IValue(json.dump()));
  WriteHead(impl_->net, archive);
  WriteFileAtomic(path, SaveArchive(archive));
}

MapPoseHeadModel MapPoseHeadModel::Load(const fs::path& path) {
  auto [archive, json] = ReadArchive(path);
  const std::string kind = json["kind"].get<std::string>();
  PC_CHECK_INPUT(kind == "map-head" || kind == "map-relative",
                 "{}: a model of kind '{}' holds no map-relative pose head",
                 path.string(),
                 kind);
  auto impl = std::make_unique<Impl>();
  try {
    impl->options = ParseHeadJson(json.at("head"));
  } catch (const nlohmann::json::exception& e) {
    ThrowInputError("{}: bad head metadata ({})", path.string(), e.what());
  }
  impl->options.Check();
  impl->net = ReadHead(*archive, impl->options, path);
  impl->net->eval();
  return MapPoseHeadModel(std::move(impl));
}

std::vector<Pose> MapPoseHeadModel::Predict(const std::vector<CoordinateMap>& maps,
                                            const std::vector<Intrinsics>& cameras,
                                            const MapFrame& frame,
                                            int threads,
                                            const std::vector<PnpResult>* starts) const {
  PC_CHECK_INPUT(
      maps.size() == cameras.size(), "{} maps but {} cameras", maps.size(), cameras.size());
  PC_ASSERT(starts == nullptr || starts->size() == maps.size(),
            "{} start poses for {} maps",
            starts == nullptr ? 0 : starts->size(),
            maps.size());
  // The head reads any grid (MapPoseHeadImpl), one grid per call.
  for (const CoordinateMap& map : maps) {
    PC_CHECK_INPUT(map.cols == maps.front().cols && map.rows == maps.front().rows,
                   "coordinate maps of {}x{} and {}x{} cells in one call",
                   maps.front().cols,
                   maps.front().rows,
                   map.cols,
                   map.rows);
  }
  const internal::ScopedTorchThreads scoped_threads(threads);
  torch::NoGradGuard no_grad;
  impl_->net->eval();
  std::vector<Pose> poses;
  for (size_t start = 0; start < maps.size(); start += kMapBatch) {
    const size_t end = std::min(maps.size(), start + kMapBatch);
    std::vector<const CoordinateMap*> batch_maps;
    std::vector<const Intrinsics*> batch_cameras;
    std::vector<const PnpResult*> batch_starts;
    for (size_t i = start; i < end; ++i) {
      batch_maps.push_back(&maps[i]);
      batch_cameras.push_back(&cameras[i]);
      if (starts != nullptr) batch_starts.push_back(&(*starts)[i]);
    }
    const std::vector<MapFrame> frames(batch_maps.size(), frame);
    const internal::HeadOutput output = impl_->net->forward(internal::MakeCellBatch(
        batch_maps, batch_cameras, frames, starts != nullptr ? &batch_starts : nullptr));
    for (const Pose& pose : DecodePoses(output.pose, frames)) poses.push_back(pose);
  }
  return poses;
}

TrainSummary MapPoseHeadModel::Train(const std::vector<CoordinateMap>& maps,
                                     const std::vector<Intrinsics>& cameras,
                                     const std::vector<Pose>& poses,
                                     const MapFrame& frame,
                                     const TrainOptions& options,
                                     const std::vector<PnpResult>* given_starts) {
  options.Check();
  PC_CHECK_INPUT(!maps.empty(), "no maps to train the pose head on");
  PC_ASSERT(given_starts == nullptr || given_starts->size() == maps.size(),
            "{} start poses for {} maps",
            given_starts == nullptr ? 0 : given_starts->size(),
            maps.size());
  PC_CHECK_INPUT(maps.size() == cameras.size() && maps.size() == poses.size(),
                 "{} maps, {} cameras and {} poses",
                 maps.size(),
                 cameras.size(),
                 poses.size());
  torch::set_num_threads(ResolveThreads(options.threads));
  torch::manual_seed(options.seed);
  std::mt19937_64 rng(options.seed);
  const int n = static_cast<int>(maps.size());
  // The maps do not change between epochs: their RANSAC-PnP starts are solved once.
  const std::vector<PnpResult> starts =
      given_starts != nullptr ? *given_starts : internal::SolveStartPoses(maps, cameras);
  const long long steps_per_epoch = (n + options.batch_size - 1) / options.batch_size;
  // Non-finite steps are skipped: an SVD of a near-degenerate fit.
  internal::CosineAdam optimizer(impl_->net->parameters(),
                                 {.learning_rate = options.learning_rate,
                                  .weight_decay = options.weight_decay,
                                  .total_steps = steps_per_epoch * options.epochs,
                                  .skip_non_finite = true});
  TrainSummary summary;
  const Stopwatch stopwatch;
  impl_->net->train();
  for (int epoch = 0; epoch < options.epochs; ++epoch) {
    const Stopwatch epoch_stopwatch;
    const std::vector<int> order = internal::SeededPermutation(rng, n);
    EpochSummary epoch_summary;
    epoch_summary.epoch = epoch + 1;
    for (int begin = 0; begin < n; begin += options.batch_size) {
      std::vector<const CoordinateMap*> batch_maps;
      std::vector<const Intrinsics*> batch_cameras;
      std::vector<const Pose*> batch_poses;
      std::vector<const PnpResult*> batch_starts;
      for (int k = begin; k < std::min(n, begin + options.batch_size); ++k) {
        const size_t i = static_cast<size_t>(order[static_cast<size_t>(k)]);
        batch_maps.push_back(&maps[i]);
        batch_cameras.push_back(&cameras[i]);
        batch_poses.push_back(&poses[i]);
        batch_starts.push_back(&starts[i]);
      }
      const std::vector<MapFrame> frames(batch_maps.size(), frame);
      const auto [translation, rotation] = PoseTargets(batch_poses, frames);
      const torch::Tensor loss = HeadLoss(impl_->net->forward(internal::MakeCellBatch(
                                              batch_maps, batch_cameras, frames, &batch_starts)),
                                          translation,
                                          rotation);
      epoch_summary.loss += optimizer.Step(loss) * static_cast<double>(batch_maps.size()) / n;
    }
    epoch_summary.seconds = epoch_stopwatch.Seconds();
    spdlog::info("head epoch {}/{}: loss {:.4f}, {:.0f} maps/s",
                 epoch + 1,
                 options.epochs,
                 epoch_summary.loss,
                 epoch_summary.seconds > 0 ? n / epoch_summary.seconds : 0.0);
    summary.epochs.push_back(epoch_summary);
    summary.images += n;
  }
  impl_->net->eval();
  summary.seconds = stopwatch.Seconds();
  return summary;
}

// ---- pretraining -----------------------------------------------------------

namespace {

// Seeds of the training and the held-out scenes never meet.
constexpr uint64_t kValidationSeedOffset = 1ULL << 48;

// The grid the held-out scenes of `options` are generated at.
MapHeadOptions HeldOutGrid(const MapHeadOptions& head, const HeadPretrainOptions& options) {
  MapHeadOptions grid = head;
  if (options.validation_cols > 0) {
    grid.cols = options.validation_cols;
    grid.rows = options.validation_rows;
  }
  return grid;
}

PretrainingSceneOptions SceneOptionsFor(const MapHeadOptions& head, SceneKind kind) {
  PretrainingSceneOptions options;
  options.kind = kind;
  options.image_sizes = {Eigen::Vector2i(head.cols * kMapCell, head.rows * kMapCell)};
  return options;
}

// The kind of the index-th scene of `options`.
SceneKind KindOf(const HeadPretrainOptions& options, uint64_t index) {
  return options.kinds[static_cast<size_t>(index % options.kinds.size())];
}

struct GeneratedBatch {
  std::vector<HeadSample> samples;
  std::vector<Intrinsics> cameras;
  std::vector<MapFrame> frames;
};

void AddScene(uint64_t scene_seed,
              int count,
              const MapHeadOptions& head,
              SceneKind kind,
              GeneratedBatch* batch) {
  const PretrainingScene scene = MakePretrainingScene(scene_seed, SceneOptionsFor(head, kind));
  MapFrame frame;
  frame.mean_t = scene.mean_t;
  frame.sigma_t = scene.sigma_t;
  for (int k = 0; k < count; ++k) {
    batch->samples.push_back(
        MakeHeadSample(scene, scene_seed * 1000003ULL + static_cast<uint64_t>(k)));
    batch->cameras.push_back(scene.camera);
    batch->frames.push_back(frame);
  }
}

internal::HeadOutput ForwardBatch(internal::MapPoseHead& net,
                                  const GeneratedBatch& batch,
                                  size_t begin,
                                  size_t end,
                                  std::vector<const Pose*>* poses) {
  std::vector<const CoordinateMap*> maps;
  std::vector<const Intrinsics*> cameras;
  for (size_t i = begin; i < end; ++i) {
    maps.push_back(&batch.samples[i].map);
    cameras.push_back(&batch.cameras[i]);
    if (poses != nullptr) poses->push_back(&batch.samples[i].world_from_cam);
  }
  const std::vector<MapFrame> frames(batch.frames.begin() + static_cast<std::ptrdiff_t>(begin),
                                     batch.frames.begin() + static_cast<std::ptrdiff_t>(end));
  return net->forward(internal::MakeCellBatch(maps, cameras, frames));
}

}  // namespace

HeadErrors PoseErrors(const std::vector<Pose>& predicted,
                      const std::vector<Pose>& truth,
                      const MapFrame& frame) {
  PC_ASSERT(predicted.size() == truth.size(),
            "{} predictions for {} poses",
            predicted.size(),
            truth.size());
  std::vector<double> translation, rotation;
  for (size_t i = 0; i < predicted.size(); ++i) {
    translation.push_back((predicted[i].translation - truth[i].translation).norm() / frame.sigma_t);
    rotation.push_back(GeodesicAngle(predicted[i].rotation, truth[i].rotation) * 180.0 /
                       std::numbers::pi);
  }
  HeadErrors errors;
  errors.samples = static_cast<int>(predicted.size());
  errors.median_translation_sigma = Median(translation);
  errors.median_rotation_deg = Median(rotation);
  return errors;
}

HeadErrors ValidateHead(const MapPoseHeadModel& head, const HeadPretrainOptions& options) {
  options.Check();
  GeneratedBatch batch;
  for (int s = 0; s < options.validation_scenes; ++s) {
    AddScene(options.seed + kValidationSeedOffset + static_cast<uint64_t>(s),
             options.validation_samples_per_scene,
             HeldOutGrid(head.options(), options),
             KindOf(options, static_cast<uint64_t>(s)),
             &batch);
  }
  std::vector<double> translation, rotation;
  for (size_t i = 0; i < batch.samples.size(); ++i) {
    const std::vector<Pose> predicted =
        head.Predict({batch.samples[i].map}, {batch.cameras[i]}, batch.frames[i], options.threads);
    const HeadErrors one =
        PoseErrors(predicted, {batch.samples[i].world_from_cam}, batch.frames[i]);
    translation.push_back(one.median_translation_sigma);
    rotation.push_back(one.median_rotation_deg);
  }
  HeadErrors errors;
  errors.samples = static_cast<int>(batch.samples.size());
  errors.median_translation_sigma = Median(translation);
  errors.median_rotation_deg = Median(rotation);
  return errors;
}

std::vector<HeadDiagnosis> DiagnoseHead(const MapPoseHeadModel& head,
                                        const HeadPretrainOptions& options) {
  options.Check();
  const internal::ScopedTorchThreads scoped_threads(options.threads);
  torch::NoGradGuard no_grad;
  internal::MapPoseHead& net = head.impl_->net;
  net->eval();
  std::vector<HeadDiagnosis> diagnoses;
  for (const SceneKind kind : options.kinds) {
    GeneratedBatch batch;
    for (int s = 0; s < options.validation_scenes; ++s) {
      AddScene(options.seed + kValidationSeedOffset + static_cast<uint64_t>(s),
               options.validation_samples_per_scene,
               HeldOutGrid(head.options(), options),
               kind,
               &batch);
    }
    std::vector<Pose> truth, final_poses, pnp_poses, start_poses, supported;
    std::vector<double> valid_cells, point_distances;
    double pnp_found = 0, start_is_pnp = 0, rounds_worse = 0, supported_is_head = 0;
    for (size_t begin = 0; begin < batch.samples.size(); begin += kMapBatch) {
      const size_t end = std::min(batch.samples.size(), begin + kMapBatch);
      const internal::HeadOutput output = ForwardBatch(net, batch, begin, end, nullptr);
      const std::vector<MapFrame> frames(batch.frames.begin() + static_cast<std::ptrdiff_t>(begin),
                                         batch.frames.begin() + static_cast<std::ptrdiff_t>(end));
      const std::vector<Pose> decoded = DecodePoses(output.pose, frames);
      const torch::Tensor centre64 = output.start_centre.to(torch::kFloat64).contiguous();
      const torch::Tensor rotation64 = output.start_rotation.to(torch::kFloat64).contiguous();
      const auto centre = centre64.accessor<double, 2>();
      const auto rotation = rotation64.accessor<double, 3>();
      const auto is_pnp = output.start_is_pnp.accessor<float, 1>();
      for (size_t i = begin; i < end; ++i) {
        const int64_t b = static_cast<int64_t>(i - begin);
        const HeadSample& sample = batch.samples[i];
        const MapFrame& frame = batch.frames[i];
        const CoordinateMap& map = sample.map;
        Eigen::Matrix3d start_rotation;
        for (int r = 0; r < 3; ++r) {
          for (int c = 0; c < 3; ++c) start_rotation(r, c) = rotation[b][r][c];
        }
        Pose start;
        start.rotation = Eigen::Quaterniond(start_rotation).normalized();
        start.translation =
            frame.mean_t +
            frame.sigma_t * Eigen::Vector3d(centre[b][0], centre[b][1], centre[b][2]);
        const PnpResult pnp = SolvePnpFromCells(
            map.points, map.valid, map.cols, map.rows, batch.cameras[i], map.cell);
        Pose pnp_pose;
        pnp_pose.translation = frame.mean_t;
        if (pnp.found) pnp_pose = pnp.world_from_cam;
        const Pose& head_pose = decoded[static_cast<size_t>(b)];
        const size_t chosen = MostSupportedPose(map.points,
                                                map.valid,
                                                map.cols,
                                                map.rows,
                                                batch.cameras[i],
                                                {head_pose, pnp_pose},
                                                map.cell);
        truth.push_back(sample.world_from_cam);
        final_poses.push_back(head_pose);
        pnp_poses.push_back(pnp_pose);
        start_poses.push_back(start);
        supported.push_back(chosen == 0 ? head_pose : pnp_pose);
        pnp_found += pnp.found ? 1 : 0;
        start_is_pnp += is_pnp[b];
        supported_is_head += chosen == 0 ? 1 : 0;
        const double start_error = (start.translation - sample.world_from_cam.translation).norm();
        const double final_error =
            (head_pose.translation - sample.world_from_cam.translation).norm();
        rounds_worse += final_error > start_error ? 1 : 0;
        valid_cells.push_back(static_cast<double>(map.CountValid()));
        std::vector<double> distances;
        for (size_t c = 0; c < map.size(); ++c) {
          if (map.valid[c] == 0) continue;
          distances.push_back(
              (map.points[c].cast<double>() - sample.world_from_cam.translation).norm() /
              frame.sigma_t);
        }
        if (!distances.empty()) point_distances.push_back(Median(distances));
      }
    }
    // Errors per query in its own scene's units, then the medians.
    const auto errors_of = [&](const std::vector<Pose>& predicted) {
      std::vector<double> translation, rotation;
      for (size_t i = 0; i < predicted.size(); ++i) {
        const HeadErrors one = PoseErrors({predicted[i]}, {truth[i]}, batch.frames[i]);
        translation.push_back(one.median_translation_sigma);
        rotation.push_back(one.median_rotation_deg);
      }
      HeadErrors errors;
      errors.samples = static_cast<int>(predicted.size());
      errors.median_translation_sigma = Median(translation);
      errors.median_rotation_deg = Median(rotation);
      return errors;
    };
    const double n = static_cast<double>(truth.size());
    HeadDiagnosis diagnosis;
    diagnosis.kind = kind;
    diagnosis.head = errors_of(final_poses);
    diagnosis.pnp = errors_of(pnp_poses);
    diagnosis.start = errors_of(start_poses);
    diagnosis.supported = errors_of(supported);
    diagnosis.pnp_found = pnp_found / n;
    diagnosis.start_is_pnp = start_is_pnp / n;
    diagnosis.rounds_worse = rounds_worse / n;
    diagnosis.supported_is_head = supported_is_head / n;
    diagnosis.median_valid_cells = Median(valid_cells);
    diagnosis.median_point_distance = point_distances.empty() ? 0.0 : Median(point_distances);
    diagnoses.push_back(diagnosis);
  }
  return diagnoses;
}

PretrainSummary MapPoseHeadModel::Pretrain(const HeadPretrainOptions& options) {
  options.Check();
  torch::set_num_threads(ResolveThreads(options.threads));
  torch::manual_seed(options.seed);
  internal::MapPoseHead& net = impl_->net;
  internal::CosineAdam optimizer(net->parameters(),
                                 {.learning_rate = options.learning_rate,
                                  .total_steps = options.steps,
                                  .skip_non_finite = true});
  PretrainSummary summary;
  const Stopwatch stopwatch;
  ProgressBar progress("pretraining", options.steps);
  uint64_t next_scene = options.seed * 1000000007ULL;
  double loss_sum = 0;
  int loss_count = 0;
  for (int step = 0; step < options.steps; ++step) {
    GeneratedBatch batch;
    while (static_cast<int>(batch.samples.size()) < options.batch_size) {
      const int count = std::min(options.samples_per_scene,
                                 options.batch_size - static_cast<int>(batch.samples.size()));
      AddScene(next_scene++,
               count,
               impl_->options,
               KindOf(options, static_cast<uint64_t>(summary.scenes)),
               &batch);
      ++summary.scenes;
    }
    net->train();
    std::vector<const Pose*> poses;
    const internal::HeadOutput output = ForwardBatch(net, batch, 0, batch.samples.size(), &poses);
    const auto [translation, rotation] = PoseTargets(poses, batch.frames);
    const double loss = optimizer.Step(HeadLoss(output, translation, rotation));
    summary.samples += static_cast<long long>(batch.samples.size());
    if (std::isfinite(loss)) loss_sum += loss;
    ++loss_count;
    progress.Advance(1);
    if ((step + 1) % options.validate_every == 0 || step + 1 == options.steps) {
      net->eval();
      const HeadErrors errors = ValidateHead(*this, options);
      spdlog::info(
          "pretrain step {}/{}: loss {:.4f}; held-out scenes: median {:.3f} sigma_t, {:.2f} deg "
          "({:.0f} s)",
          step + 1,
          options.steps,
          loss_sum / loss_count,
          errors.median_translation_sigma,
          errors.median_rotation_deg,
          stopwatch.Seconds());
      loss_sum = 0;
      loss_count = 0;
      summary.validation = errors;
    }
  }
  progress.Finish();
  net->eval();
  summary.seconds = stopwatch.Seconds();
  return summary;
}

// ---- coordinates from depth -------------------------------------------------

CoordinateMap CoordinatesFromDepth(const std::vector<float>& depth,
                                   const std::vector<float>* alpha,
                                   const Pose& world_from_cam,
                                   const Intrinsics& camera,
                                   int cell) {
  const size_t pixels = static_cast<size_t>(camera.width) * camera.height;
  PC_CHECK_INPUT(depth.size() == pixels,
                 "a depth map of {} values for a {}x{} camera",
                 depth.size(),
                 camera.width,
                 camera.height);
  PC_CHECK_INPUT(alpha == nullptr || alpha->size() == pixels, "alpha and depth sizes differ");
  CoordinateMap map;
  map.cell = cell;
  map.cols = camera.width / cell;
  map.rows = camera.height / cell;
  map.points.assign(static_cast<size_t>(map.cols) * map.rows, Eigen::Vector3f::Zero());
  map.valid.assign(map.points.size(), 0);
  const Eigen::Matrix3d rotation = world_from_cam.RotationMatrix();
  std::vector<double> values;
  for (int row = 0; row < map.rows; ++row) {
    for (int col = 0; col < map.cols; ++col) {
      values.clear();
      for (int y = row * cell; y < (row + 1) * cell; ++y) {
        for (int x = col * cell; x < (col + 1) * cell; ++x) {
          const size_t i = static_cast<size_t>(y) * camera.width + x;
          const float d = depth[i];
          if (!(std::isfinite(d) && d > 0)) continue;
          if (alpha != nullptr && !((*alpha)[i] >= 0.5f)) continue;
          values.push_back(d);
        }
      }
      if (values.empty()) continue;
      const double d = Median(values);
      const Eigen::Vector2d centre = map.CellCentre(col, row);
      const Eigen::Vector3d in_camera(
          d * (centre.x() - camera.cx) / camera.fx, d * (centre.y() - camera.cy) / camera.fy, d);
      const size_t index = map.Index(col, row);
      map.points[index] = (rotation * in_camera + world_from_cam.translation).cast<float>();
      map.valid[index] = 1;
    }
  }
  return map;
}

double MedianCoordinateError(const std::vector<CoordinateMap>& predicted,
                             const std::vector<CoordinateMap>& targets) {
  PC_CHECK_INPUT(predicted.size() == targets.size(),
                 "{} maps against {} targets",
                 predicted.size(),
                 targets.size());
  std::vector<double> errors;
  for (size_t k = 0; k < predicted.size(); ++k) {
    PC_CHECK_INPUT(predicted[k].size() == targets[k].size(), "map {}: grids differ", k);
    for (size_t i = 0; i < targets[k].size(); ++i) {
      if (predicted[k].valid[i] == 0 || targets[k].valid[i] == 0) continue;
      errors.push_back((predicted[k].points[i] - targets[k].points[i]).norm());
    }
  }
  PC_CHECK_INPUT(!errors.empty(), "no cell is valid in both the predicted and the target maps");
  return Median(errors);
}

std::string ReadModelKind(const fs::path& path) {
  return ReadArchive(path).second["kind"].get<std::string>();
}

// ---- the map-relative regressor ---------------------------------------------

struct MapRegressor::Impl {
  MapModelInfo info;
  // source -> refiner (when the frame refinement is on) -> head.
  std::unique_ptr<internal::CoordinateMapSource> source;
  internal::FrameRefiner refiner;
  MapPoseHeadModel head;

  explicit Impl(MapPoseHeadModel h) : head(std::move(h)) {}
  std::vector<Intrinsics> Cameras(size_t n) const {
    return std::vector<Intrinsics>(n, info.camera);
  }
};

MapRegressor::MapRegressor(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MapRegressor::MapRegressor(MapRegressor&&) noexcept = default;
MapRegressor& MapRegressor::operator=(MapRegressor&&) noexcept = default;
MapRegressor::~MapRegressor() = default;

const MapModelInfo& MapRegressor::info() const { return impl_->info; }
MapPoseHeadModel& MapRegressor::head() { return impl_->head; }

MapRegressor MapRegressor::Create(const SceneCoordinateOptions& options,
                                  MapPoseHeadModel head,
                                  const std::vector<Pose>& training_poses,
                                  const Intrinsics& camera,
                                  uint64_t seed) {
  options.Check();
  camera.Check("camera");
  auto impl = std::make_unique<Impl>(std::move(head));
  impl->info.coordinates = options;
  impl->info.head = impl->head.options();
  impl->info.frame = MapFrame::FromPoses(training_poses);
  impl->info.camera = camera.Resized(options.input_width, options.input_height);
  const internal::ScopedTorchSeed scoped_seed(seed);
  impl->source = internal::MakeCoordinateSource(impl->info);
  return MapRegressor(std::move(impl));
}

void MapRegressor::Save(const fs::path& path) const {
  const MapModelInfo& info = impl_->info;
  nlohmann::json json = {{"format", kFormatName}, {"version", 2}, {"kind", "map-relative"}};
  json["head"] = HeadJson(impl_->head.options());  // its rounds may have been set since
  json["coordinates"] = {{"input_width", info.coordinates.input_width},
                         {"input_height", info.coordinates.input_height},
                         {"width", info.coordinates.width},
                         {"source", CoordinateSourceName(info.coordinates.source)}};
  const FrameRefineOptions& refine = info.coordinates.frame_refine;
  if (refine.enabled()) {
    json["coordinates"]["frame_refine"] = {{"frames", refine.frames},
                                           {"reach", refine.reach},
                                           {"rounds", refine.rounds},
                                           {"metres_per_radian", refine.metres_per_radian}};
  }
  json["translation_mean"] = {info.frame.mean_t.x(), info.frame.mean_t.y(), info.frame.mean_t.z()};
  json["sigma_t"] = info.frame.sigma_t;
  json["camera"] = {{"width", info.camera.width},
                    {"height", info.camera.height},
                    {"fx", info.camera.fx},
                    {"fy", info.camera.fy},
                    {"cx", info.camera.cx},
                    {"cy", info.camera.cy}};
  torch::serialize::OutputArchive archive;
  archive.write(kMetadataKey, c10::IValue(json.dump()));
  WriteHead(impl_->head.impl_->net, archive);
  const std::vector<torch::serialize::OutputArchive> alive = impl_->source->Save(archive);
  if (info.coordinates.frame_refine.enabled()) impl_->refiner.Save(archive);
  WriteFileAtomic(path, SaveArchive(archive));
}

MapRegressor MapRegressor::Load(const fs::path& path) {
  auto [archive, json] = ReadArchive(path);
  RequireKind(json, path, "map-relative");
  MapModelInfo info;
  try {
    info.head = ParseHeadJson(json.at("head"));
    const nlohmann::json& c = json.at("coordinates");
    info.coordinates.input_width = c.at("input_width").get<int>();
    info.coordinates.input_height = c.at("input_height").get<int>();
    info.coordinates.width = c.at("width").get<int>();
    info.coordinates.source = ParseCoordinateSource(c.value("source", std::string("network")),
                                                    path.string() + " (coordinates.source)");
    // Absent in files without the frame refinement (and those of earlier versions).
    if (c.contains("frame_refine")) {
      const nlohmann::json& r = c.at("frame_refine");
      info.coordinates.frame_refine.frames = r.at("frames").get<int>();
      info.coordinates.frame_refine.reach = r.at("reach").get<int>();
      info.coordinates.frame_refine.rounds = r.at("rounds").get<int>();
      info.coordinates.frame_refine.metres_per_radian = r.at("metres_per_radian").get<double>();
    }
    const auto mean = json.at("translation_mean").get<std::array<double, 3>>();
    info.frame.mean_t = Eigen::Vector3d(mean[0], mean[1], mean[2]);
    info.frame.sigma_t = json.at("sigma_t").get<double>();
    const nlohmann::json& k = json.at("camera");
    info.camera.width = k.at("width").get<int>();
    info.camera.height = k.at("height").get<int>();
    info.camera.fx = k.at("fx").get<double>();
    info.camera.fy = k.at("fy").get<double>();
    info.camera.cx = k.at("cx").get<double>();
    info.camera.cy = k.at("cy").get<double>();
  } catch (const nlohmann::json::exception& e) {
    ThrowInputError("{}: bad map-relative model metadata ({})", path.string(), e.what());
  }
  try {
    info.head.Check();
    info.coordinates.Check();
  } catch (const InputError& e) {
    ThrowInputError("{}: {}", path.string(), e.what());
  }
  info.camera.Check(path.string() + " (camera)");
  PC_CHECK_INPUT(info.frame.sigma_t > 0, "{}: sigma_t must be positive", path.string());
  auto head_impl = std::make_unique<MapPoseHeadModel::Impl>();
  head_impl->options = info.head;
  head_impl->net = ReadHead(*archive, info.head, path);
  head_impl->net->eval();
  auto impl = std::make_unique<Impl>(MapPoseHeadModel(std::move(head_impl)));
  impl->info = info;
  impl->source = internal::MakeCoordinateSource(info);
  impl->source->Load(*archive, path.string());
  if (info.coordinates.frame_refine.enabled()) {
    impl->refiner.Load(*archive,
                       path.string(),
                       info.coordinates.input_width,
                       info.coordinates.input_height,
                       static_cast<int64_t>(info.coordinates.cols()) * info.coordinates.rows());
  }
  return MapRegressor(std::move(impl));
}

namespace {

void CheckInputImages(const ImageCache& images, const MapModelInfo& info) {
  PC_CHECK_INPUT(images.size() > 0, "no images (empty dataset?)");
  PC_CHECK_INPUT(images.width == info.coordinates.input_width &&
                     images.height == info.coordinates.input_height,
                 "images are {}x{} but the coordinate network's input is {}x{}",
                 images.width,
                 images.height,
                 info.coordinates.input_width,
                 info.coordinates.input_height);
}

}  // namespace

TrainSummary MapRegressor::TrainCoordinates(const ImageCache& images,
                                            const std::vector<CoordinateMap>& targets,
                                            const TrainOptions& options,
                                            const CellRefineOptions& refine_options,
                                            const std::vector<CoordinateMap>& fine_targets,
                                            const std::vector<Pose>& poses) {
  options.Check();
  refine_options.Check();
  const MapModelInfo& info = impl_->info;
  CheckInputImages(images, info);
  PC_CHECK_INPUT(targets.size() == images.size(),
                 "{} images but {} coordinate targets",
                 images.size(),
                 targets.size());
  const Stopwatch stopwatch;
  TrainSummary summary = impl_->source->Fit(images, targets, fine_targets, options, refine_options);
  if (info.coordinates.frame_refine.enabled()) {
    // Build() checks the fine targets and poses against the images.
    PC_CHECK_INPUT(!fine_targets.empty() && !poses.empty(),
                   "the frame refinement needs the fine targets and poses of the training frames");
    const Stopwatch frames_watch;
    const internal::ScopedTorchThreads scoped_threads(options.threads);
    std::vector<CoordinateMap> own = impl_->source->Predict(images);
    impl_->refiner.Fit(
        images, fine_targets, poses, info.camera, info.coordinates.frame_refine, &own);
    spdlog::info("coordinates: the {} training frames' maps refined against the others ({:.1f} s)",
                 images.size(),
                 frames_watch.Seconds());
  }
  summary.seconds = stopwatch.Seconds();
  return summary;
}

std::vector<CoordinateMap> MapRegressor::PredictCoordinates(const ImageCache& images,
                                                            int threads) const {
  const MapModelInfo& info = impl_->info;
  CheckInputImages(images, info);
  const internal::ScopedTorchThreads scoped_threads(threads);
  std::vector<CoordinateMap> maps = impl_->source->Predict(images);
  if (!info.coordinates.frame_refine.enabled() || impl_->refiner.empty()) return maps;
  impl_->refiner.Refine(images, info.camera, info.coordinates.frame_refine, &maps);
  return maps;
}

std::vector<CoordinateMap> MapRegressor::PredictCoordinatesAfter(const ImageCache& before,
                                                                 const ImageCache& images,
                                                                 int threads) const {
  if (images.size() == 0) return {};
  if (before.size() == 0) return PredictCoordinates(images, threads);
  std::vector<int> tail;
  for (size_t i = impl_->source->Skippable(before.size()); i < before.size(); ++i) {
    tail.push_back(static_cast<int>(i));
  }
  ImageCache joined = before.Subset(tail);
  joined.Append(images);
  std::vector<CoordinateMap> maps = PredictCoordinates(joined, threads);
  maps.erase(maps.begin(), maps.begin() + static_cast<std::ptrdiff_t>(tail.size()));
  return maps;
}

std::vector<PnpResult> MapRegressor::StartPoses(const std::vector<CoordinateMap>& maps,
                                                int threads) const {
  const internal::ScopedTorchThreads scoped_threads(threads);
  return internal::SolveStartPoses(maps, impl_->Cameras(maps.size()));
}

TrainSummary MapRegressor::FinetuneHead(const ImageCache& images,
                                        const std::vector<Pose>& poses,
                                        const TrainOptions& options) {
  const Stopwatch stopwatch;
  const std::vector<CoordinateMap> maps = PredictCoordinates(images, options.threads);
  const std::vector<PnpResult> starts = StartPoses(maps, options.threads);
  const double map_seconds = stopwatch.Seconds();
  TrainSummary summary = FinetuneHeadOnMaps(maps, starts, poses, options);
  summary.feature_seconds += map_seconds;
  summary.seconds += map_seconds;
  return summary;
}

TrainSummary MapRegressor::FinetuneHeadOnMaps(const std::vector<CoordinateMap>& maps,
                                              const std::vector<PnpResult>& starts,
                                              const std::vector<Pose>& poses,
                                              const TrainOptions& options) {
  PC_CHECK_INPUT(
      starts.size() == maps.size(), "{} start poses for {} maps", starts.size(), maps.size());
  for (const CoordinateMap& map : maps) {
    PC_CHECK_INPUT(map.cols == impl_->info.coordinates.cols() &&
                       map.rows == impl_->info.coordinates.rows() && map.cell == kMapCell,
                   "a {}x{} coordinate map of {} px cells, but the model's grid is {}x{} of {}",
                   map.cols,
                   map.rows,
                   map.cell,
                   impl_->info.coordinates.cols(),
                   impl_->info.coordinates.rows(),
                   kMapCell);
  }
  return impl_->head.Train(
      maps, impl_->Cameras(maps.size()), poses, impl_->info.frame, options, &starts);
}

namespace {

// The poses of RANSAC-PnP results (of maps seen through `info.camera`); a
// miss gets the training centre and the identity rotation, counted in
// *failures.
std::vector<Pose> PnpPoses(const std::vector<PnpResult>& results,
                           const MapModelInfo& info,
                           int* failures) {
  std::vector<Pose> poses;
  int missed = 0;
  for (const PnpResult& result : results) {
    if (result.found) {
      poses.push_back(result.world_from_cam);
    } else {
      Pose fallback;
      fallback.translation = info.frame.mean_t;
      poses.push_back(fallback);
      ++missed;
    }
  }
  if (failures != nullptr) *failures = missed;
  return poses;
}

void CheckTargetFrames(const TargetFrames& frames,
                       const MapModelInfo& info,
                       const char* what,
                       bool need_targets,
                       bool need_fine) {
  if (frames.images.size() == 0) return;
  PC_CHECK_INPUT(frames.images.width == info.coordinates.input_width &&
                     frames.images.height == info.coordinates.input_height,
                 "{} images are {}x{} but the coordinate network's input is {}x{}",
                 what,
                 frames.images.width,
                 frames.images.height,
                 info.coordinates.input_width,
                 info.coordinates.input_height);
  PC_CHECK_INPUT(frames.poses.size() == frames.images.size(),
                 "{} {} images but {} poses",
                 frames.images.size(),
                 what,
                 frames.poses.size());
  PC_CHECK_INPUT(!need_targets || frames.targets.size() == frames.images.size(),
                 "{} {} images but {} coordinate targets (the splat's depth at their poses)",
                 frames.images.size(),
                 what,
                 frames.targets.size());
  PC_CHECK_INPUT(!need_fine || frames.fine_targets.size() == frames.images.size(),
                 "{} {} images but {} fine coordinate targets (the splat's depth at their poses)",
                 frames.images.size(),
                 what,
                 frames.fine_targets.size());
}

}  // namespace

AdaptSummary MapRegressor::Adapt(const TargetFrames& real,
                                 const TargetFrames& synthetic,
                                 const MapAdaptOptions& options,
                                 const TrainOptions& head) {
  options.Check();
  head.Check();
  const Stopwatch stopwatch;
  const MapModelInfo& info = impl_->info;
  CheckInputImages(real.images, info);
  const bool reaches_maps = options.mode != AdaptMode::kHead;
  const bool refines = info.coordinates.frame_refine.enabled();
  const std::string mode(AdaptModeName(options.mode));
  if (reaches_maps) {
    PC_CHECK_INPUT(info.coordinates.source == CoordinateSource::kNetwork,
                   "--adapt {}: a patch-index model cannot take new frames (its index keeps the "
                   "cells' points, not the frames it was built from); use --adapt head, or "
                   "train it again with the synthetic frames",
                   mode);
    PC_CHECK_INPUT(options.mode == AdaptMode::kMap || refines,
                   "--adapt frames: the model has no frame refinement to add the synthetic "
                   "frames to (trained with refine_frames 0); use --adapt map or head");
  }
  const bool map = options.mode == AdaptMode::kMap;
  CheckTargetFrames(real, info, "real", map, false);
  CheckTargetFrames(synthetic, info, "synthetic", map, reaches_maps && refines);
  ImageCache mixed = real.images;
  std::vector<Pose> poses = real.poses;
  PC_CHECK_INPUT(
      poses.size() == mixed.size(), "{} real images but {} poses", mixed.size(), poses.size());
  if (synthetic.images.size() > 0) {
    mixed.Append(synthetic.images);
    poses.insert(poses.end(), synthetic.poses.begin(), synthetic.poses.end());
  }
  AdaptSummary summary;
  summary.mode = options.mode;
  if (map) {
    std::vector<CoordinateMap> targets = real.targets;
    targets.insert(targets.end(), synthetic.targets.begin(), synthetic.targets.end());
    spdlog::info(
        "adapt map: the scene-coordinate network fine-tuned on {} real + {} synthetic "
        "frames ({} epochs, then the output layers refit for {})",
        real.images.size(),
        synthetic.images.size(),
        options.coordinates.epochs,
        options.refine.epochs);
    // Fit goes on from the network's current (the baseline's) weights, with
    // the head's seed and threads.
    TrainOptions coordinates = options.coordinates;
    coordinates.seed = head.seed;
    coordinates.threads = head.threads;
    summary.coordinates = impl_->source->Fit(mixed, targets, {}, coordinates, options.refine);
  }
  // frames keeps the real frames' kept maps and refines the synthetic
  // frames' against all the others; map changed the network's maps, so every
  // frame's kept map is computed again, each against the others.
  const bool new_frames = synthetic.images.size() > 0;
  if (reaches_maps && refines && !impl_->refiner.empty() && (map || new_frames)) {
    const Stopwatch frames_watch;
    const internal::ScopedTorchThreads scoped_threads(head.threads);
    const FrameRefineOptions& refine_options = info.coordinates.frame_refine;
    if (map) {
      const internal::FrameMatcher& kept = impl_->refiner.frames();
      ImageCache frames = impl_->refiner.Images();
      std::vector<CoordinateMap> fine = kept.FineTargets();
      std::vector<Pose> frame_poses = kept.poses();
      frames.Append(synthetic.images);
      fine.insert(fine.end(), synthetic.fine_targets.begin(), synthetic.fine_targets.end());
      frame_poses.insert(frame_poses.end(), synthetic.poses.begin(), synthetic.poses.end());
      std::vector<CoordinateMap> own = impl_->source->Predict(frames);
      impl_->refiner.Fit(frames, fine, frame_poses, info.camera, refine_options, &own);
    } else {
      std::vector<CoordinateMap> own = impl_->source->Predict(synthetic.images);
      impl_->refiner.AddFrames(synthetic.images,
                               synthetic.fine_targets,
                               synthetic.poses,
                               info.camera,
                               refine_options,
                               &own);
    }
    summary.frames_added = static_cast<int>(synthetic.images.size());
    summary.refinement_frames = static_cast<int>(impl_->refiner.frames().frames());
    summary.refine_frames_seconds = frames_watch.Seconds();
    spdlog::info(
        "adapt {}: {} synthetic frames joined the refinement's frames ({} in all); {} "
        "refined against the others ({:.1f} s)",
        mode,
        synthetic.images.size(),
        summary.refinement_frames,
        map ? "every frame's map" : "the synthetic frames' maps",
        summary.refine_frames_seconds);
  }
  summary.head = FinetuneHead(mixed, poses, head);
  summary.seconds = stopwatch.Seconds();
  return summary;
}

const std::vector<Pose>& MapPredictions::Reported(PoseChoice choice) const {
  return choice == PoseChoice::kSupported ? supported : head;
}

std::vector<Pose> MoreSupportedPoses(const std::vector<CoordinateMap>& maps,
                                     const std::vector<Intrinsics>& cameras,
                                     const std::vector<Pose>& a,
                                     const std::vector<Pose>& b,
                                     int* a_count) {
  PC_CHECK_INPUT(
      cameras.size() == maps.size() && a.size() == maps.size() && b.size() == maps.size(),
      "{} maps, {} cameras and {} and {} poses to choose from",
      maps.size(),
      cameras.size(),
      a.size(),
      b.size());
  std::vector<Pose> chosen(maps.size());
  int taken = 0;
  for (size_t i = 0; i < maps.size(); ++i) {
    const CoordinateMap& map = maps[i];
    const size_t k = MostSupportedPose(
        map.points, map.valid, map.cols, map.rows, cameras[i], {a[i], b[i]}, map.cell);
    chosen[i] = k == 0 ? a[i] : b[i];
    taken += k == 0 ? 1 : 0;
  }
  if (a_count != nullptr) *a_count = taken;
  return chosen;
}

MapPredictions MapRegressor::PredictBoth(const ImageCache& images, int threads) const {
  const std::vector<CoordinateMap> maps = PredictCoordinates(images, threads);
  return PredictFromMaps(maps, StartPoses(maps, threads), threads);
}

MapPredictions MapRegressor::PredictFromMaps(const std::vector<CoordinateMap>& maps,
                                             const std::vector<PnpResult>& starts,
                                             int threads) const {
  PC_CHECK_INPUT(
      starts.size() == maps.size(), "{} start poses for {} maps", starts.size(), maps.size());
  MapPredictions predictions;
  predictions.head =
      impl_->head.Predict(maps, impl_->Cameras(maps.size()), impl_->info.frame, threads, &starts);
  predictions.pnp = PnpPoses(starts, impl_->info, &predictions.pnp_failures);
  predictions.supported = MoreSupportedPoses(maps,
                                             impl_->Cameras(maps.size()),
                                             predictions.head,
                                             predictions.pnp,
                                             &predictions.head_supported);
  return predictions;
}

std::vector<Pose> MapRegressor::Predict(const ImageCache& images, int threads) const {
  const std::vector<CoordinateMap> maps = PredictCoordinates(images, threads);
  return impl_->head.Predict(maps, impl_->Cameras(maps.size()), impl_->info.frame, threads);
}

std::vector<Pose> MapRegressor::PredictPnp(const ImageCache& images,
                                           int threads,
                                           int* failures) const {
  return PnpPoses(StartPoses(PredictCoordinates(images, threads), threads), impl_->info, failures);
}

}  // namespace posecompass
