#include "posecompass/regressor/any_regressor.h"

#include <spdlog/spdlog.h>

#include <cstdlib>
#include <tuple>

#include "posecompass/render/renderer.h"
#include "posecompass/util/error.h"
#include "posecompass/util/stopwatch.h"

#ifndef POSECOMPASS_SOURCE_DIR
#define POSECOMPASS_SOURCE_DIR "."
#endif

namespace posecompass {

namespace fs = std::filesystem;

AnyRegressor::AnyRegressor(PoseRegressor image) : image_(std::move(image)) {}
AnyRegressor::AnyRegressor(MapRegressor map) : map_(std::move(map)) {}

AnyRegressor AnyRegressor::Load(const fs::path& path, std::optional<RegressorKind> expected) {
  const std::string kind = ReadModelKind(path);
  if (expected) {
    const std::string_view wanted = RegressorKindName(*expected);
    PC_CHECK_INPUT(kind == wanted,
                   "{}: a model of kind '{}', not '{}' (pass --regressor {})",
                   path.string(),
                   kind,
                   wanted,
                   kind);
  }
  if (kind == "image") return AnyRegressor(PoseRegressor::Load(path));
  if (kind == "map-relative") return AnyRegressor(MapRegressor::Load(path));
  ThrowInputError(
      "{}: a model of kind '{}' is not a pose regressor (a pretrained head goes to --head)",
      path.string(),
      kind);
}

RegressorKind AnyRegressor::kind() const {
  return map_ ? RegressorKind::kMapRelative : RegressorKind::kImage;
}

int AnyRegressor::input_width() const {
  return map_ ? map_->info().coordinates.input_width : image_->info().input_width;
}

int AnyRegressor::input_height() const {
  return map_ ? map_->info().coordinates.input_height : image_->info().input_height;
}

std::vector<Pose> AnyRegressor::Predict(const ImageCache& images, int threads) const {
  return map_ ? map_->Predict(images, threads) : image_->Predict(images, threads);
}

TrainSummary AnyRegressor::FinetuneHead(const ImageCache& images,
                                        const std::vector<Pose>& poses,
                                        const TrainOptions& options) {
  return map_ ? map_->FinetuneHead(images, poses, options)
              : image_->FinetuneHead(images, poses, options);
}

AdaptSummary AnyRegressor::Adapt(const TargetFrames& real,
                                 const TargetFrames& synthetic,
                                 const MapAdaptOptions& options,
                                 const TrainOptions& head,
                                 const std::string& model) {
  if (map_) return map_->Adapt(real, synthetic, options, head);
  PC_CHECK_INPUT(options.mode == AdaptMode::kHead,
                 "--adapt {}: {} is an image-kind model, which has no coordinate maps to adapt "
                 "(use --adapt head)",
                 AdaptModeName(options.mode),
                 model);
  ImageCache images = real.images;
  std::vector<Pose> poses = real.poses;
  images.Append(synthetic.images);
  poses.insert(poses.end(), synthetic.poses.begin(), synthetic.poses.end());
  AdaptSummary summary;
  summary.head = image_->FinetuneHead(images, poses, head);
  summary.seconds = summary.head.seconds;
  return summary;
}

void AnyRegressor::Save(const fs::path& path) const {
  if (map_) {
    map_->Save(path);
  } else {
    image_->Save(path);
  }
}

fs::path DefaultHeadPath() {
  if (const char* path = std::getenv("POSECOMPASS_MAP_HEAD"); path != nullptr && *path != 0) {
    return path;
  }
  return fs::path(POSECOMPASS_SOURCE_DIR) / "models" / "map_head.pt";
}

namespace {

// SplatCoordinateTargets at each of `cells` from one depth render per pose.
std::vector<std::vector<CoordinateMap>> SplatTargetsAt(const GaussianScene& splat,
                                                       const Similarity& splat_from_world,
                                                       const std::vector<Pose>& poses,
                                                       const Intrinsics& camera,
                                                       int threads,
                                                       const std::vector<int>& cells) {
  RenderOptions options;
  options.threads = threads;
  Renderer renderer(options);
  const PreparedScene prepared(splat);
  const float depth_scale = static_cast<float>(1.0 / splat_from_world.scale);
  std::vector<std::vector<CoordinateMap>> targets(cells.size());
  for (auto& maps : targets) maps.reserve(poses.size());
  RenderResult result;
  for (const Pose& pose : poses) {
    renderer.Render(prepared, splat_from_world.TransformPose(pose), camera, &result);
    std::vector<float> depth(result.depth.data.begin(), result.depth.data.end());
    for (float& d : depth) d *= depth_scale;
    for (size_t k = 0; k < cells.size(); ++k) {
      targets[k].push_back(CoordinatesFromDepth(depth, &result.alpha.data, pose, camera, cells[k]));
    }
  }
  return targets;
}

}  // namespace

std::vector<CoordinateMap> SplatCoordinateTargets(const GaussianScene& splat,
                                                  const Similarity& splat_from_world,
                                                  const std::vector<Pose>& poses,
                                                  const Intrinsics& camera,
                                                  int threads,
                                                  int cell) {
  return std::move(SplatTargetsAt(splat, splat_from_world, poses, camera, threads, {cell}).front());
}

void AddSplatTargets(const GaussianScene& splat,
                     const Similarity& splat_from_world,
                     const Intrinsics& camera,
                     int threads,
                     bool coarse,
                     bool fine,
                     TargetFrames* frames) {
  std::vector<int> cells;
  if (coarse) cells.push_back(kMapCell);
  if (fine) cells.push_back(2);
  if (cells.empty() || frames->poses.empty()) return;
  std::vector<std::vector<CoordinateMap>> rendered =
      SplatTargetsAt(splat, splat_from_world, frames->poses, camera, threads, cells);
  if (coarse) frames->targets = std::move(rendered.front());
  if (fine) frames->fine_targets = std::move(rendered.back());
}

AdaptTargetsNeeded AdaptTargets(AdaptMode mode, const MapModelInfo& info) {
  AdaptTargetsNeeded needed;
  needed.coarse = mode == AdaptMode::kMap;
  needed.fine = mode != AdaptMode::kHead && info.coordinates.frame_refine.enabled();
  return needed;
}

std::pair<int, int> MapInputSize(const fs::path& head_path, const Intrinsics& camera) {
  const MapPoseHeadModel head =
      MapPoseHeadModel::Load(head_path.empty() ? DefaultHeadPath() : head_path);
  return MapInputFor(head.options(), camera);
}

MapRegressor TrainMapRegressor(const ImageCache& images,
                               const std::vector<Pose>& poses,
                               const Intrinsics& camera,
                               const GaussianScene& splat,
                               const Similarity& splat_from_world,
                               const MapTrainingOptions& options,
                               MapTrainingReport* report) {
  const fs::path head_path = options.head.empty() ? DefaultHeadPath() : options.head;
  PC_CHECK_INPUT(fs::exists(head_path),
                 "{}: no pretrained pose head (run posecompass pretrain-head, or pass --head)",
                 head_path.string());
  MapPoseHeadModel head = MapPoseHeadModel::Load(head_path);
  SceneCoordinateOptions coordinates;
  std::tie(coordinates.input_width, coordinates.input_height) = MapInputFor(head.options(), camera);
  coordinates.width = options.width;
  coordinates.source = options.source;
  coordinates.frame_refine = options.source == CoordinateSource::kNetwork
                                 ? options.frame_refine
                                 : FrameRefineOptions::Off();
  PC_CHECK_INPUT(
      images.width == coordinates.input_width && images.height == coordinates.input_height,
      "images are {}x{} but the pose head {} reads a {}x{} input",
      images.width,
      images.height,
      head_path.string(),
      coordinates.input_width,
      coordinates.input_height);
  const Intrinsics input_camera = camera.Resized(coordinates.input_width, coordinates.input_height);
  const Stopwatch targets_watch;
  // The patch index's sub-cell refinement and the frame refinement also read
  // a point per 2x2 pixels.
  const bool fine =
      options.source == CoordinateSource::kPatchIndex || coordinates.frame_refine.enabled();
  std::vector<std::vector<CoordinateMap>> rendered =
      SplatTargetsAt(splat,
                     splat_from_world,
                     poses,
                     input_camera,
                     options.training.threads,
                     fine ? std::vector<int>{kMapCell, 2} : std::vector<int>{kMapCell});
  const std::vector<CoordinateMap> targets = std::move(rendered[0]);
  const std::vector<CoordinateMap> fine_targets =
      fine ? std::move(rendered[1]) : std::vector<CoordinateMap>{};
  MapTrainingReport local;
  local.target_seconds = targets_watch.Seconds();
  spdlog::info(
      "coordinate targets: {} depth renders in {:.1f} s", targets.size(), local.target_seconds);
  MapRegressor regressor =
      MapRegressor::Create(coordinates, std::move(head), poses, camera, options.training.seed);
  local.summary = regressor.TrainCoordinates(
      images, targets, options.training, options.refine, fine_targets, poses);
  local.train_error_m = MedianCoordinateError(
      regressor.PredictCoordinates(images, options.training.threads), targets);
  spdlog::info("coordinate network: median 3D error {:.3f} m on the {} training frames ({:.0f} s)",
               local.train_error_m,
               targets.size(),
               local.summary.seconds);
  if (report != nullptr) *report = local;
  return regressor;
}

}  // namespace posecompass
