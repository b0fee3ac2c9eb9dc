// A plain libtorch-autograd version of the renderer's forward semantics
// (DESIGN §6, exactly as render/reference_renderer.h computes them): the
// gradient oracle that the hand-written backward pass is tested against.
// Every (Gaussian, pixel) pair is evaluated densely, so it is meant for tiny
// images and tens of Gaussians; it is written to be read, not to be fast.
//
// The discrete decisions (the culls, the power > 0 and alpha < 1/255 skips,
// the 1e-4 stop, the 0.99 cap, the Jacobian's clamp, max(0, .) on colours and
// max(., 1e-10) on the depth's denominator) are taken from the values without
// gradient and applied as index selections and torch::where masks, so a
// clamped or skipped value gets exactly zero gradient, as in the backward.
#pragma once

#include <torch/types.h>  // tensors and autograd only: not the whole of <torch/torch.h>

#include <array>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/scene/gaussians.h"

namespace posecompass {

// The raw parameters of a GaussianScene as leaf tensors (double, CPU);
// requires_grad is set by whoever makes them.
struct TorchGaussians {
  torch::Tensor positions;       // [N, 3], scene frame
  torch::Tensor log_scales;      // [N, 3], scale = exp(log_scale)
  torch::Tensor rotations;       // [N, 4], w x y z, unnormalised
  torch::Tensor opacity_logits;  // [N], opacity = sigmoid(logit)
  torch::Tensor sh;              // [N, 3, K], channel-major, K = (degree + 1)^2
};

// Double copies of `scene`'s parameters, each with requires_grad(true).
TorchGaussians ToTorch(const GaussianScene& scene);

struct TorchRender {
  torch::Tensor rgb;    // [H, W, 3], C + T * background
  torch::Tensor alpha;  // [H, W], 1 - T
  torch::Tensor depth;  // [H, W], expected view-space z: D / max(1 - T, 1e-10)
};

// Renders `g` from `world_from_cam` through the pinhole `camera`, per pixel
// over every Gaussian. `sh_degree` is the active SH degree (at most the one
// that K implies); coefficients above it are ignored and get zero gradient.
// Throws InputError when the tensors' shapes disagree or sh_degree is out of
// range. When every Gaussian is culled the outputs do not depend on `g`.
TorchRender TorchReferenceRender(const TorchGaussians& g,
                                 int sh_degree,
                                 const Pose& world_from_cam,
                                 const Intrinsics& camera,
                                 const std::array<double, 3>& background = {0.0, 0.0, 0.0},
                                 double near_plane = 0.2);

}  // namespace posecompass
