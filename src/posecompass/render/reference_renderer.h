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

// Renders `scene` from `world_from_cam` through the pinhole `camera`.
ReferenceImage ReferenceRender(const GaussianScene& scene,
                               const Pose& world_from_cam,
                               const Intrinsics& camera,
                               const std::array<double, 3>& background = {0.0, 0.0, 0.0},
                               double near_plane = 0.2);

// The SH colour of coefficients `sh` ([3, (degree+1)^2], channel-major) seen
// along the unit direction `dir`: max(0, sum + 0.5), basis written out term by term.
std::array<double, 3> ReferenceShColor(int degree, const float* sh, const double dir[3]);

}  // namespace posecompass
