// The differentiable rasterizer that 3DGS reconstruction trains with: a
// forward pass with the renderer's semantics (DESIGN §6 "Renderer
// semantics") and its exact backward pass (DESIGN §6 "Reconstruction").
//
// Forward: every Gaussian is projected in double precision (view transform,
// EWA projection with the clamped Jacobian and the 0.3 px^2 low-pass, SH
// colour), sorted front to back by view z (ties by index), binned into 16x16
// pixel tiles by its exact alpha >= 1/255 circle, and blended per tile in
// double (images written as float). Backward: each tile walks its list back to front, recovering
// the transmittance before each Gaussian by division (alpha <= 0.99), and writes the per-(Gaussian,
// tile) gradients of the 2D mean, conic, opacity, colour and depth; these are summed per Gaussian
// in tile order, then pushed through the projection per Gaussian. A Gaussian skipped in the forward
// (culled, off the tile, power > 0, alpha < 1/255, behind the 1e-4 stop) gets no gradient from that
// pixel; a value clamped in the forward (alpha at 0.99, a colour channel at 0, x/z or y/z at the
// Jacobian's clamp) passes no gradient.
//
// Determinism: tiles are independent and the reduction runs in a fixed order,
// so the gradients are the same bytes for any thread count.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/image/image.h"
#include "posecompass/scene/gaussians.h"

namespace posecompass {

struct RasterOptions {
  // Worker threads; 0 uses every core. Results never depend on it.
  int threads = 0;
  // Linear RGB added as T * background.
  std::array<float, 3> background = {0.0f, 0.0f, 0.0f};
  // Gaussians with view-space z <= near_plane are culled.
  double near_plane = 0.2;
};

// dLoss/d(raw parameter) for every Gaussian, in GaussianScene's layouts.
struct SceneGradients {
  std::vector<float> positions;       // [N, 3]
  std::vector<float> log_scales;      // [N, 3]
  std::vector<float> rotations;       // [N, 4]
  std::vector<float> opacity_logits;  // [N]
  std::vector<float> sh;              // [N, 3, K]
  // dLoss/d(2D mean) in pixels, [N, 2]: the view-space position gradient that
  // adaptive density control accumulates.
  std::vector<float> mean2d;

  // Sizes every array for `scene` and sets it to zero.
  void Reset(const GaussianScene& scene);
};

struct RasterImages {
  Image rgb;    // [H, W, 3] C + T * background
  Image alpha;  // [H, W, 1] 1 - T
  Image depth;  // [H, W, 1] D / max(1 - T, 1e-10)
};

struct RasterStats {
  size_t visible = 0;        // Gaussians projected and on screen
  size_t tile_entries = 0;   // (Gaussian, tile) pairs
  std::uint64_t blends = 0;  // (Gaussian, pixel) pairs composited
};

class DifferentiableRasterizer {
 public:
  explicit DifferentiableRasterizer(const RasterOptions& options = {});
  ~DifferentiableRasterizer();
  DifferentiableRasterizer(const DifferentiableRasterizer&) = delete;
  DifferentiableRasterizer& operator=(const DifferentiableRasterizer&) = delete;

  const RasterOptions& options() const;

  // Renders `scene` with its SH coefficients up to `active_sh_degree` (<=
  // scene.sh_degree; higher ones are ignored), keeping what Backward needs.
  // The scene must stay unchanged until Backward. Throws InputError for an
  // inconsistent scene or camera.
  void Forward(const GaussianScene& scene,
               int active_sh_degree,
               const Pose& world_from_cam,
               const Intrinsics& camera,
               RasterImages* out);

  // The gradients of a loss whose derivatives with respect to the last
  // Forward's images are d_rgb [H, W, 3], d_alpha [H, W] and d_depth [H, W]
  // (either of the last two may be null: zero). Overwrites *gradients (sized
  // for the scene).
  void Backward(const float* d_rgb,
                const float* d_alpha,
                const float* d_depth,
                SceneGradients* gradients);

  // Per Gaussian of the last Forward: 1 if it was projected on screen.
  const std::vector<std::uint8_t>& visible() const;
  // Per Gaussian of the last Forward: the radius in pixels of the circle
  // holding its alpha >= 1/255, 0 where it was not visible.
  const std::vector<float>& radii() const;
  const RasterStats& stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace posecompass
