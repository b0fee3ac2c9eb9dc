// The map-relative regressor's first stage (DESIGN §7): where the coordinate
// map of an image comes from. One interface, two implementations: the
// scene-coordinate network (trained on the training frames' targets, then
// its output layers refit per cell) and the patch index (patch_index.h,
// built from the targets; nothing trained). MapRegressor composes a source,
// the frame refiner (frame_refiner.h) and the pose head. Internal to the
// regressor module, like map_network.h.
#pragma once

#include <torch/torch.h>

#include <memory>
#include <string>
#include <vector>

#include "posecompass/regressor/common/image_cache.h"
#include "posecompass/regressor/common/regressor_options.h"
#include "posecompass/regressor/common/training.h"
#include "posecompass/regressor/map_relative/map_regressor.h"
#include "posecompass/synth/coordinate_maps.h"

namespace posecompass::internal {

class CoordinateMapSource {
 public:
  virtual ~CoordinateMapSource() = default;

  // Fits the source to targets[i] (cells of kMapCell px) of images[i] (the
  // caller checks their sizes and counts); fine_targets (cells of 2 px, one
  // per image, or none) and `refine` where the source uses them. Sets torch's
  // thread count and seeds its generator from `options`.
  virtual TrainSummary Fit(const ImageCache& images,
                           const std::vector<CoordinateMap>& targets,
                           const std::vector<CoordinateMap>& fine_targets,
                           const TrainOptions& options,
                           const CellRefineOptions& refine) = 0;
  // The map of each image (of the size it was fitted on), every cell valid,
  // on torch's current thread count.
  virtual std::vector<CoordinateMap> Predict(const ImageCache& images) const = 0;
  // How many of the first `count` images of a cache can be left out without
  // changing a bit of the later images' maps (Predict works in batches from
  // the first image; MapRegressor::PredictCoordinatesAfter). 0: none.
  virtual size_t Skippable(size_t count) const = 0;

  // Writes the source into a model's archive, and reads it back; Load throws
  // InputError naming `where` when the archive holds no such source. Save
  // returns the nested archives to keep alive until `archive` is written:
  // torch's pickler memoizes a module that is shared when it is written, so
  // the file's bytes depend on it (the network's archive has always been).
  virtual std::vector<torch::serialize::OutputArchive> Save(
      torch::serialize::OutputArchive& archive) const = 0;
  virtual void Load(torch::serialize::InputArchive& archive, const std::string& where) = 0;
};

// The source `info.coordinates.source` names, of `info`'s grid and
// normalisation. Its network's initial weights are drawn from torch's
// generator (seed it first, or Load() weights over them).
std::unique_ptr<CoordinateMapSource> MakeCoordinateSource(const MapModelInfo& info);

}  // namespace posecompass::internal
