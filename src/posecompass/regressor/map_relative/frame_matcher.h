// The training frames kept for matching below a cell: each frame's image, a
// world point per 2x2 pixels (its splat depth back-projected) and its pose.
// Two users: the patch index refines its matches with Search, and the
// coordinate network's maps are refined against the training frames nearest
// their RANSAC-PnP pose (RefineMaps; FrameRefineOptions in
// regressor_options.h).
//
// Search compares the query cell's 16x16-pixel patch (channel means removed,
// unit length) with the frame's patches centred up to `reach` whole pixels
// from a given pixel (normalised cross-correlation), places the best shift to
// a fraction of a pixel by a parabola through its neighbours per axis, and
// reads the frame's fine points there (bilinear over the valid ones).
// Internal to the regressor module, like map_network.h.
#pragma once

#include <torch/torch.h>

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/regressor/common/image_cache.h"
#include "posecompass/regressor/common/regressor_options.h"
#include "posecompass/synth/coordinate_maps.h"

namespace posecompass::internal {

class FrameMatcher {
 public:
  static constexpr int kFine = 2;   // pixels of a fine point's cell
  static constexpr int kSide = 16;  // the compared patches' side, pixels

  struct Match {
    float score = 0.0f;  // normalised cross-correlation of the best shift, in [-1, 1]
    bool found = false;  // false where no fine point around the match is valid
    Eigen::Vector3f point = Eigen::Vector3f::Zero();
  };

  FrameMatcher() = default;
  // images[i] with fine_targets[i] (cells of kFine px) and poses[i]
  // (world_from_cam; empty when only Search is used). Throws InputError when
  // sizes disagree.
  static FrameMatcher Build(const ImageCache& images,
                            const std::vector<CoordinateMap>& fine_targets,
                            const std::vector<Pose>& poses = {});

  bool empty() const { return images_.numel() == 0; }
  int64_t frames() const { return empty() ? 0 : images_.size(0); }
  int width() const { return width_; }
  int height() const { return height_; }
  bool has_poses() const { return !empty() && static_cast<int64_t>(poses_.size()) == frames(); }
  // The frames as Build took them: their images, fine targets (cells of
  // kFine px, the invalid points zero) and poses (world_from_cam, or none).
  ImageCache Images() const;
  std::vector<CoordinateMap> FineTargets() const;
  const std::vector<Pose>& poses() const { return poses_; }

  // Reused buffers of Search (one per thread).
  struct Scratch {
    std::vector<float> values;
    std::vector<double> table;
  };
  static constexpr int kPatchValues = kSide * kSide * 3;
  // The query image's kSide x kSide x 3 patch centred on pixel corner (x, y)
  // of a width x height image, edge pixels repeated outside, its channel
  // means removed and scaled to unit length (zero when flat), into `out`
  // (kPatchValues floats).
  static void CutQuery(const std::uint8_t* image, int width, int height, int x, int y, float* out);
  // The best match of a patch cut by CutQuery in training frame `frame`,
  // searched around pixel corner (centre_x, centre_y).
  Match Search(const float* query,
               int64_t frame,
               int centre_x,
               int centre_y,
               int reach,
               Scratch* scratch) const;

  // Refines maps[i] (cells of kMapCell px over images[i], the frames' size)
  // against the training frames nearest its RANSAC-PnP pose through
  // `camera` (FrameRefineOptions), never against frame itself[i] (the
  // training frame image i is, or -1; `itself` empty: none is). A map where
  // PnP finds no pose, and a cell that lands outside every chosen frame, keep
  // their points. Needs poses.
  void RefineMaps(const ImageCache& images,
                  const Intrinsics& camera,
                  const FrameRefineOptions& options,
                  const std::vector<int64_t>& itself,
                  std::vector<CoordinateMap>* maps) const;

  // Writes "images", "fine_points", "fine_valid" and, with poses, "poses".
  void Save(torch::serialize::OutputArchive& archive) const;
  // Throws InputError (naming `where`) when those tensors are missing or do
  // not fit together, or when `need_poses` and there are none.
  static FrameMatcher Load(torch::serialize::InputArchive& archive,
                           const std::string& where,
                           bool need_poses);

 private:
  int width_ = 0;  // pixels of the frames
  int height_ = 0;
  torch::Tensor images_;       // [N, H, W, 3] uint8
  torch::Tensor fine_points_;  // [N, H / 2, W / 2, 3] world points, metres
  torch::Tensor fine_valid_;   // [N, H / 2, W / 2] uint8
  std::vector<Pose> poses_;    // world_from_cam per frame, or none
};

}  // namespace posecompass::internal
