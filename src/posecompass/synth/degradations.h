// What a 3DGS reconstruction suffers where its training views saw little,
// applied to a splat: holes, blur, faded opacity and floaters. Each damage
// touches only the Gaussians whose centre lies in a Region.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/scene/gaussians.h"
#include "posecompass/synth/synthetic_scene.h"

namespace posecompass {

// Which Gaussians a degradation applies to, by centre (scene frame).
using Region = std::function<bool(const Eigen::Vector3f& position)>;

// Removes the Gaussians inside blobs of radius 1.2 `hole_radius` centred on a
// jittered grid of cell 2 `hole_radius`, a cell holding a blob with
// probability `fraction` (so about that share of the region goes). Keeps the
// order of the rest. Deterministic in the seed.
void PunchHoles(
    const Region& where, double fraction, double hole_radius, uint64_t seed, GaussianScene* splat);

// Replaces each colour by the Gaussian-weighted mean (sigma = radius / 2) of
// the colours within `radius` metres (a low-pass) and scales the first two
// scale axes (a patch Gaussian's in-plane ones) by `factor`.
void BlurGaussians(const Region& where, double factor, double radius, GaussianScene* splat);

// Multiplies the opacity by `factor` (the result clamped to [1e-6, 1 - 1e-6]).
void FadeOpacity(const Region& where, double factor, GaussianScene* splat);

// Appends `count` randomly rotated Gaussians uniform inside `box`, scales
// size * [0.5, 1.5), opacity in [0.4, 0.8), random colours. Deterministic in
// the seed.
void AddFloaters(const Box3d& box, int count, double size, uint64_t seed, GaussianScene* splat);

// The fraction of the views (every max(1, n / 120)-th of the n given) whose
// image holds a point in front of their near plane (view z > 0.2): how well a
// reconstruction from those views constrains the point.
class ViewCoverage {
 public:
  ViewCoverage(const std::vector<Pose>& world_from_cams, const Intrinsics& camera);
  double operator()(const Eigen::Vector3f& p_in_world) const;

 private:
  Intrinsics camera_;
  std::vector<Pose> cam_from_world_;
};

}  // namespace posecompass
