// Either pose regressor behind one interface, for the stages and commands
// that do the same with both (load, predict, fine-tune the head, save), and
// the map-relative regressor's training from a dataset and a splat.
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/similarity.h"
#include "posecompass/regressor/common/regressor_options.h"
#include "posecompass/regressor/image/pose_regressor.h"
#include "posecompass/regressor/map_relative/map_regressor.h"
#include "posecompass/scene/gaussians.h"

namespace posecompass {

class AnyRegressor {
 public:
  explicit AnyRegressor(PoseRegressor image);
  explicit AnyRegressor(MapRegressor map);
  // Reads a model of either kind; with `expected`, throws InputError naming
  // the file when the file is of the other kind.
  static AnyRegressor Load(const std::filesystem::path& path,
                           std::optional<RegressorKind> expected = std::nullopt);

  RegressorKind kind() const;
  int input_width() const;  // pixels: images are loaded at this size
  int input_height() const;
  PoseRegressor* image() { return image_ ? &*image_ : nullptr; }
  MapRegressor* map() { return map_ ? &*map_ : nullptr; }

  std::vector<Pose> Predict(const ImageCache& images, int threads) const;
  // The head on real + synthetic images, the rest frozen.
  TrainSummary FinetuneHead(const ImageCache& images,
                            const std::vector<Pose>& poses,
                            const TrainOptions& options);
  // MapRegressor::Adapt for the map-relative kind; the image kind takes
  // AdaptMode::kHead only (FinetuneHead on real + synthetic) and throws
  // InputError for the others, naming `model` (the model's file).
  AdaptSummary Adapt(const TargetFrames& real,
                     const TargetFrames& synthetic,
                     const MapAdaptOptions& options,
                     const TrainOptions& head,
                     const std::string& model);
  void Save(const std::filesystem::path& path) const;

 private:
  std::optional<PoseRegressor> image_;
  std::optional<MapRegressor> map_;
};

// The shipped pretrained pose head (models/map_head.pt of the source tree),
// or $POSECOMPASS_MAP_HEAD when set.
std::filesystem::path DefaultHeadPath();

// The coordinate targets of DESIGN §7 from a splat: its depth render at each
// pose (splat_from_world * pose, depth back in dataset units) through
// `camera`, valid where alpha >= 0.5, one point per cell x cell pixels.
std::vector<CoordinateMap> SplatCoordinateTargets(const GaussianScene& splat,
                                                  const Similarity& splat_from_world,
                                                  const std::vector<Pose>& poses,
                                                  const Intrinsics& camera,
                                                  int threads,
                                                  int cell = kMapCell);

// Fills frames->targets (with `coarse`) and frames->fine_targets (with
// `fine`) with the splat's depth at frames->poses through `camera` (the
// model's camera at its input size), as TrainMapRegressor makes the training
// frames' targets: one depth render per pose.
void AddSplatTargets(const GaussianScene& splat,
                     const Similarity& splat_from_world,
                     const Intrinsics& camera,
                     int threads,
                     bool coarse,
                     bool fine,
                     TargetFrames* frames);

// Which targets MapRegressor::Adapt needs in `mode` from a model with `info`:
// coarse (the network's fine-tune) and fine (the frame refinement's frames).
struct AdaptTargetsNeeded {
  bool coarse = false;  // of the real and synthetic frames
  bool fine = false;    // of the synthetic frames
  bool any() const { return coarse || fine; }
};
AdaptTargetsNeeded AdaptTargets(AdaptMode mode, const MapModelInfo& info);

struct MapTrainingReport {
  TrainSummary summary;
  double train_error_m = 0;   // median 3D error on the training frames after training
  double target_seconds = 0;  // rendering the depth targets
};

// A map-relative regressor for `images` (at the head's input size, cols*8 x
// rows*8) with poses `poses`: loads the pretrained head, renders the splat's
// depth targets and trains the coordinate network on them. `camera` is the
// dataset's camera (any size with the input's aspect ratio). The options
// (MapTrainingOptions, regressor_options.h) are the caller's to Check().
MapRegressor TrainMapRegressor(const ImageCache& images,
                               const std::vector<Pose>& poses,
                               const Intrinsics& camera,
                               const GaussianScene& splat,
                               const Similarity& splat_from_world,
                               const MapTrainingOptions& options,
                               MapTrainingReport* report);

// The input size the map-relative regressor trains on with `head_path`
// (empty: the shipped head) for images seen by `camera` (MapInputFor).
std::pair<int, int> MapInputSize(const std::filesystem::path& head_path, const Intrinsics& camera);

}  // namespace posecompass
