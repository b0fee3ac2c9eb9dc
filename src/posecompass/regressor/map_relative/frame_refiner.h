// The map-relative regressor's second stage (FrameRefineOptions): the
// coordinate network's maps refined against the training frames nearest
// their RANSAC-PnP pose (FrameMatcher::RefineMaps). A training frame (by its
// name, FrameSet) is answered with its own refined map, computed once against
// the other frames and kept. Internal to the regressor module, like
// map_network.h.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/regressor/common/image_cache.h"
#include "posecompass/regressor/common/regressor_options.h"
#include "posecompass/regressor/map_relative/frame_matcher.h"
#include "posecompass/regressor/map_relative/frame_set.h"
#include "posecompass/synth/coordinate_maps.h"

namespace posecompass::internal {

class FrameRefiner {
 public:
  // No training frames yet: Refine() is not to be called.
  bool empty() const { return frames_.empty(); }

  // Keeps the training frames (images with their fine targets and poses;
  // Build checks them), then refines `maps` (their source maps) each against
  // the other frames, and keeps the refined maps.
  void Fit(const ImageCache& images,
           const std::vector<CoordinateMap>& fine_targets,
           const std::vector<Pose>& poses,
           const Intrinsics& camera,
           const FrameRefineOptions& options,
           std::vector<CoordinateMap>* maps);
  // Adds frames (images with their fine targets and poses) to the kept ones
  // and keeps their maps, `maps` (their source maps) refined each against all
  // the other frames, old and new; the old frames keep their kept maps.
  void AddFrames(const ImageCache& images,
                 const std::vector<CoordinateMap>& fine_targets,
                 const std::vector<Pose>& poses,
                 const Intrinsics& camera,
                 const FrameRefineOptions& options,
                 std::vector<CoordinateMap>* maps);
  // Refines maps[i] (the source's map of images[i]) seen through `camera`;
  // a training frame gets its kept map.
  void Refine(const ImageCache& images,
              const Intrinsics& camera,
              const FrameRefineOptions& options,
              std::vector<CoordinateMap>* maps) const;

  // The kept training frames (images, fine targets and poses), as Fit took them.
  const FrameMatcher& frames() const { return frames_; }
  // Their images with their names (unnamed in a file of before the names).
  ImageCache Images() const;

  // "frame_refine" in a model's archive: the frames, their names and their
  // kept maps. A file without the names (of before them) tells its frames by
  // their pixels, as it did (frame_set.h).
  void Save(torch::serialize::OutputArchive& archive) const;
  // Throws InputError naming `where` when the archive holds no frames, or
  // frames that are not width x height or maps that are not of `cells` cells.
  void Load(torch::serialize::InputArchive& archive,
            const std::string& where,
            int width,
            int height,
            int64_t cells);

 private:
  FrameMatcher frames_;
  // Refine's work on maps[k] for the images `refined` of `images` (indices),
  // images[k] being training frame itself[j] for the j-th of them, or -1.
  void RefineSome(const ImageCache& images,
                  const std::vector<int>& refined,
                  const std::vector<int64_t>& itself,
                  const Intrinsics& camera,
                  const FrameRefineOptions& options,
                  std::vector<CoordinateMap>* maps) const;

  FrameSet kept_;  // the frames (by name), with their refined maps once fitted
};

}  // namespace posecompass::internal
