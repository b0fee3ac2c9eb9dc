// The map-relative regressor's libtorch parts (DESIGN §7): the scene-coordinate
// network, the tokens of a coordinate map and the scene-agnostic pose head.
// Internal to the regressor module, like network.h.
#pragma once

#include <torch/torch.h>

#include <map>
#include <tuple>
#include <utility>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/pnp/pnp.h"
#include "posecompass/regressor/map_relative/map_regressor.h"
#include "posecompass/synth/coordinate_maps.h"

namespace posecompass::internal {

// Image -> normalised world coordinates at 1/8 resolution [B, 3, H, W] ->
// [B, 3, H/8, W/8], in units of (X - mean_t) / sigma_t:
// - the image standardised per image and channel (exposure changes between
//   frames become a no-op);
// - three stride-2 3x3 conv stages (32, 64, `width` channels) and a 3x3
//   layer at 1/4;
// - four residual blocks at 1/8 (two 3x3 convs each, the first dilated 1, 2,
//   4, 1: a receptive field over most of a 160x120 view);
// - a global context: the features average-pooled to a 4x3 grid, through a
//   two-layer MLP to a per-channel scale and shift of every cell (FiLM): where
//   in the scene the view is, for cells whose own patch is ambiguous;
// - three 1x1 layers to 3 channels on the features and the cell's position in
//   the image (x, y in [-1, 1]).
class SceneCoordinateNetImpl : public torch::nn::Module {
 public:
  explicit SceneCoordinateNetImpl(int width);
  torch::Tensor forward(const torch::Tensor& images);
  // forward() in two parts: the per-cell features [B, width + 2, H/8, W/8]
  // (after the context, with the cell's image position) and the three 1x1
  // output layers on them (any [M, width + 2, h, w]).
  torch::Tensor Features(const torch::Tensor& images);
  torch::Tensor Output(const torch::Tensor& features);
  torch::nn::Sequential& output_layers() { return output_; }

 private:
  torch::nn::Sequential stem_;
  torch::nn::ModuleList blocks_;
  torch::nn::Sequential context_;
  torch::nn::Sequential output_;
};
TORCH_MODULE(SceneCoordinateNet);

// The cells of a batch of maps as the head reads them.
struct CellBatch {
  int cols = 0;  // the maps' cell grid (every map of a batch has the same)
  int rows = 0;
  torch::Tensor points;  // [B, N, 3] (X - mean_t) / sigma_t, 0 where invalid, N = cols * rows
  torch::Tensor rays;    // [B, N, 3] unit camera-frame rays K^-1 [u v 1] / norm
  torch::Tensor valid;   // [B, N, 1] 1 or 0
  // The RANSAC-PnP pose of each map (pnp/pnp.h), in the same units, where
  // it found one: a candidate start of the head's re-weighted rounds.
  torch::Tensor start_rotation;  // [B, 3, 3] world_from_cam rotation
  torch::Tensor start_centre;    // [B, 3] normalised camera centre
  torch::Tensor start_found;     // [B] 1 or 0
};

// Unit rays through the cell centres (8c + 4, 8r + 4) of a cols x rows grid
// seen by `camera` (the camera of the cols*8 x rows*8 image): [N, 3].
torch::Tensor CellRays(const Intrinsics& camera, int cols, int rows, int cell);

// The RANSAC-PnP pose of each map seen by cameras[k] (SolvePnpFromCells),
// solved on torch's threads; the same as MakeCellBatch would solve.
std::vector<PnpResult> SolveStartPoses(const std::vector<CoordinateMap>& maps,
                                       const std::vector<Intrinsics>& cameras);

// Cells of `maps[k]` (each cols x rows) with rays from cameras[k], the
// normalisation of frames[k] and the RANSAC-PnP start poses: starts[k] when
// given (SolveStartPoses of the same map and camera), else solved here.
CellBatch MakeCellBatch(const std::vector<const CoordinateMap*>& maps,
                        const std::vector<const Intrinsics*>& cameras,
                        const std::vector<MapFrame>& frames,
                        const std::vector<const PnpResult*>* starts = nullptr);

// The scene-agnostic pose head; it reads any cell grid (the grid it was
// pretrained on is MapHeadOptions::cols x rows). Tokens: each 2x2 block of cells (rows and
// columns padded to even with invalid cells) is one token of 4 x (point,
// ray, valid) = 28 numbers, embedded linearly to `width`, then a transformer
// encoder (`layers` layers, `heads` heads, feed-forward 2 x width). Pooling is
// geometric: from each token the head predicts, for its 4 cells, a distance
// along the ray (softplus) and a weight (sigmoid, times validity). Each of
// 128 fixed 4-cell subsets (one cell per image quadrant) gives a pose
// hypothesis, the weighted Procrustes fit of its camera-frame points
// (distance * ray) to its world points, and the RANSAC-PnP pose of the map
// is one more; the hypothesis with the largest soft inlier count over all
// cells (no gradient flows through the choice) is refined by `solver_iterations` re-weighted
// rounds (weights times a Cauchy factor of each ray's angular residual;
// camera centre = weighted least-squares intersection of the world-frame rays
// through their points; rotation = weighted Procrustes of the rays to the
// directions from that centre). Output [B, 9]: the normalised translation
// (3), then the rotation's first two columns (6) as RotationFrom6d reads them.
struct HeadOutput {
  torch::Tensor pose;  // [B, 9]
  // Per cell, in the head's (token) order, M = 4 x tokens:
  torch::Tensor distance;      // [B, M, 1] predicted distance along the ray, normalised units
  torch::Tensor inlier_logit;  // [B, M, 1] logit of the cell's weight
  torch::Tensor points;        // [B, M, 3] the input points, rays and validity in that order
  torch::Tensor rays;
  torch::Tensor valid;
  // Where the re-weighted rounds started (no gradient), for diagnosis:
  torch::Tensor start_centre;    // [B, 3] normalised camera centre of the chosen hypothesis
  torch::Tensor start_rotation;  // [B, 3, 3] its world_from_cam rotation
  torch::Tensor start_is_pnp;    // [B] 1 where the chosen hypothesis is the RANSAC-PnP pose
};

class MapPoseHeadImpl : public torch::nn::Module {
 public:
  explicit MapPoseHeadImpl(const MapHeadOptions& options);
  HeadOutput forward(const CellBatch& cells);
  void set_rounds(HeadRounds rounds) { options_.rounds = rounds; }

 private:
  // The best hypothesis, without gradient: rotation [B, 3, 3], centre
  // [B, 3] and its index [B] (0: the RANSAC-PnP pose).
  std::tuple<torch::Tensor, torch::Tensor, torch::Tensor> StartPose(
      const torch::Tensor& x,
      const torch::Tensor& p,
      const torch::Tensor& ray,
      const torch::Tensor& prior,
      const CellBatch& cells,
      const torch::Tensor& subsets) const;
  // The round's centre weights: `weight`, or with HeadRounds::kAngle divided
  // by each point's squared distance from `centre` (no gradient through the
  // factor; see the definition for its scale and floor).
  torch::Tensor CentreWeight(const torch::Tensor& x,
                             const torch::Tensor& centre,
                             const torch::Tensor& weight) const;
  // The fixed hypothesis subsets of a cols x rows grid, made once per grid.
  const torch::Tensor& HypothesisCells(int cols, int rows);
  static constexpr int kHypotheses = 128;
  static constexpr int kCellsPerHypothesis = 4;
  static constexpr double kScoreScale = 0.01;          // squared chord, ~5.7 degrees
  static constexpr double kFinalScale = 0.0005;        // ~1.3 degrees
  static constexpr double kMinSquaredDistance = 1e-6;  // normalised units
  // kAngle: no point is taken nearer the centre than sqrt(this) x the rms distance.
  static constexpr double kNearestFraction = 0.01;
  MapHeadOptions options_;
  // Per grid (cols, rows): [kHypotheses * kCellsPerHypothesis] cell indices, token order.
  std::map<std::pair<int, int>, torch::Tensor> hypothesis_cells_;
  torch::nn::Linear embed_{nullptr};
  torch::nn::TransformerEncoder encoder_{nullptr};
  torch::nn::Linear cell_output_{nullptr};
};
TORCH_MODULE(MapPoseHead);

}  // namespace posecompass::internal
