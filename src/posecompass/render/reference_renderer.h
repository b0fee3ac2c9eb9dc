// A plain reference renderer for the tests: double precision, per pixel, no
// tiles; each pixel walks the whole depth-sorted list (DESIGN §6 read
// literally), skipping only Gaussians whose enclosing circle (from the largest
// eigenvalue and the exact 1/255 condition) misses its row or the pixel. Slow;
// the oracle the fast renderer is checked against.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/scene/gaussians.h"

namespace posecompass {

struct ReferenceImage {
  int width = 0;
  int height = 0;
  std::vector<double> rgb;    // [H, W, 3]
  std::vector<double> alpha;  // [H, W]
  std::vector<double> depth;  // [H, W]
  std::vector<int> blends;    // [H, W] Gaussians composited per pixel
  std::uint64_t total_blends = 0;
};

// The raw parameters of a GaussianScene (same layout and meaning) held in
// double precision, so gradient tests can take finite differences finer than
// a float's resolution.
struct ReferenceGaussians {
  int sh_degree = 0;                   // 0..3; coefficients per channel = (sh_degree + 1)^2
  std::vector<double> positions;       // [N, 3], scene frame
  std::vector<double> log_scales;      // [N, 3], scale = exp(log_scale)
  std::vector<double> rotations;       // [N, 4], w x y z, normalised when used
  std::vector<double> opacity_logits;  // [N], opacity = sigmoid(logit)
  std::vector<double> sh;              // [N, 3, K], channel-major, k = 0 is f_dc

  size_t size() const { return opacity_logits.size(); }
  int sh_coefficients() const { return (sh_degree + 1) * (sh_degree + 1); }
};

// The exact double copies of `scene`'s parameters.
ReferenceGaussians ToReferenceGaussians(const GaussianScene& scene);

// Renders `scene` from `world_from_cam` through the pinhole `camera`.
ReferenceImage ReferenceRender(const ReferenceGaussians& scene,
                               const Pose& world_from_cam,
                               const Intrinsics& camera,
                               const std::array<double, 3>& background = {0.0, 0.0, 0.0},
                               double near_plane = 0.2);
// The same on the float scene (its parameters converted exactly to double).
ReferenceImage ReferenceRender(const GaussianScene& scene,
                               const Pose& world_from_cam,
                               const Intrinsics& camera,
                               const std::array<double, 3>& background = {0.0, 0.0, 0.0},
                               double near_plane = 0.2);

// The SH colour of coefficients `sh` ([3, (degree+1)^2], channel-major) seen
// along the unit direction `dir`: max(0, sum + 0.5), basis written out term by term.
std::array<double, 3> ReferenceShColor(int degree, const float* sh, const double dir[3]);
std::array<double, 3> ReferenceShColor(int degree, const double* sh, const double dir[3]);

}  // namespace posecompass
