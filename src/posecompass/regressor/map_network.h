// The map-relative regressor's libtorch parts (DESIGN §7): the scene-coordinate
// network, the tokens of a coordinate map and the scene-agnostic pose head.
// Internal to the regressor module, like network.h.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/regressor/map_regressor.h"
#include "posecompass/synth/coordinate_maps.h"

namespace posecompass::internal {

// Image -> normalised world coordinates at 1/8 resolution: three stride-2
// 3x3 conv stages (32, 64, `width` channels), two more 3x3 layers at 1/8 (the
// second dilated, for context), then two 1x1 layers to 3 channels:
// [B, 3, H, W] -> [B, 3, H/8, W/8], in units of (X - mean_t) / sigma_t.
class SceneCoordinateNetImpl : public torch::nn::Module {
 public:
  explicit SceneCoordinateNetImpl(int width);
  torch::Tensor forward(const torch::Tensor& images);

 private:
  torch::nn::Sequential layers_;
};
TORCH_MODULE(SceneCoordinateNet);

// The cells of a batch of maps as the head reads them.
struct CellBatch {
  torch::Tensor points;  // [B, N, 3] (X - mean_t) / sigma_t, 0 where invalid
  torch::Tensor rays;    // [B, N, 3] unit camera-frame rays K^-1 [u v 1] / norm
  torch::Tensor valid;   // [B, N, 1] 1 or 0
};

// Unit rays through the cell centres (8c + 4, 8r + 4) of a cols x rows grid
// seen by `camera` (the camera of the cols*8 x rows*8 image): [N, 3].
torch::Tensor CellRays(const Intrinsics& camera, int cols, int rows, int cell);

// Cells of `maps[k]` (each cols x rows) with rays from cameras[k] and the
// normalisation of frames[k].
CellBatch MakeCellBatch(const std::vector<const CoordinateMap*>& maps,
                        const std::vector<const Intrinsics*>& cameras,
                        const std::vector<MapFrame>& frames);

// The scene-agnostic pose head. Tokens: each 2x2 block of cells (rows and
// columns padded to even with invalid cells) is one token of 4 x (point,
// ray, valid) = 28 numbers, embedded linearly to `width`, then a transformer
// encoder (`layers` layers, `heads` heads, feed-forward 2 x width). Pooling is
// geometric: from each token the head predicts, for its 4 cells, a distance
// along the ray (softplus) and a weight (sigmoid, times validity); the pose is
// the weighted Procrustes fit of the camera-frame points distance * ray to the
// world points, refined by `solver_iterations` rounds of re-weighted
// alternation (camera centre = weighted least-squares intersection of the
// world-frame rays through their points; rotation = weighted Procrustes of
// the rays to the directions from that centre; weights times a Cauchy factor
// of each ray's angular residual). Output [B, 9]: the normalised translation
// (3), then the rotation's first two columns (6) as RotationFrom6d reads them.
struct HeadOutput {
  torch::Tensor pose;  // [B, 9]
  // Per cell, in the head's (token) order, M = 4 x tokens:
  torch::Tensor distance;      // [B, M, 1] predicted distance along the ray, normalised units
  torch::Tensor inlier_logit;  // [B, M, 1] logit of the cell's weight
  torch::Tensor points;        // [B, M, 3] the input points, rays and validity in that order
  torch::Tensor rays;
  torch::Tensor valid;
};

class MapPoseHeadImpl : public torch::nn::Module {
 public:
  explicit MapPoseHeadImpl(const MapHeadOptions& options);
  HeadOutput forward(const CellBatch& cells);

 private:
  MapHeadOptions options_;
  torch::nn::Linear embed_{nullptr};
  torch::nn::TransformerEncoder encoder_{nullptr};
  torch::nn::Linear cell_output_{nullptr};
};
TORCH_MODULE(MapPoseHead);

}  // namespace posecompass::internal
