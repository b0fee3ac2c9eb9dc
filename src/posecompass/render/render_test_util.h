// Scenes, cameras and comparisons shared by the renderer's tests.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/image/image.h"
#include "posecompass/render/reference_renderer.h"
#include "posecompass/scene/gaussians.h"

namespace posecompass::render_test {

// n random Gaussians in the view frustum of the identity camera at depths
// [2, 8]: anisotropic scales 0.01..0.3, random rotations, opacity logits in
// [-4, 5] with a few +/-inf, SH coefficients of `sh_degree`. Fixed by `seed`.
GaussianScene RandomScene(std::uint32_t seed, size_t n, int sh_degree);

// One Gaussian: isotropic scale, identity rotation, opacity, f_dc chosen so the
// degree-0 colour is `color`.
GaussianScene SingleGaussian(
    double x, double y, double z, double scale, double opacity, const double color[3]);
// Appends a Gaussian like SingleGaussian's to `scene` (degree 0 scenes only).
void AddGaussian(GaussianScene* scene,
                 double x,
                 double y,
                 double z,
                 double scale,
                 double opacity,
                 const double color[3]);

// A pinhole camera: fx = fy = focal, principal point at the image centre.
Intrinsics TestCamera(int width, int height, double focal);

// world_from_cam looking from `eye` at `target`, image y along -up (OpenCV axes).
Pose LookAt(const Eigen::Vector3d& eye,
            const Eigen::Vector3d& target,
            const Eigen::Vector3d& up = Eigen::Vector3d(0, -1, 0));

// Fraction of values with |a - b| <= tolerance; `a` is the fast image.
double FractionWithin(const Image& a, const std::vector<double>& b, double tolerance);
double MaxAbsDifference(const Image& a, const std::vector<double>& b);
// Bytewise equality of the float data.
bool SameBits(const Image& a, const Image& b);

// The shared data folder (POSECOMPASS_SHARED_DATA).
std::filesystem::path SharedData();

}  // namespace posecompass::render_test
