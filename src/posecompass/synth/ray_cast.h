// Exact images of a synthetic scene by ray casting its patches analytically
// (no Gaussians): per pixel the colour, the view depth and the 3D scene point
// of the first surface hit, i.e. ground-truth scene coordinates.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/image/image.h"
#include "posecompass/synth/synthetic_scene.h"

namespace posecompass {

// The first patch a ray meets.
struct RayHit {
  int patch = -1;       // index into SyntheticScene::patches; -1: the ray hits nothing
  double distance = 0;  // along the (unit) ray direction, metres
  Eigen::Vector3d p_in_scene = Eigen::Vector3d::Zero();  // the hit point, scene frame
  Eigen::Vector3d colour = Eigen::Vector3d::Zero();      // the texture there; 0 without a hit

  bool hit() const { return patch >= 0; }
};

// Casts the ray origin + s direction (s > 0, `direction` of unit length) and
// returns the nearest hit; a hit at exactly the same distance on two patches
// goes to the first. Patches are two-sided; edges are inclusive (1 nm slack).
RayHit CastRay(const SyntheticScene& scene,
               const Eigen::Vector3d& origin,
               const Eigen::Vector3d& direction);

struct RayCastOptions {
  // Colour samples per pixel along each axis, at ((k + 0.5) / n) within the
  // pixel, averaged (an anti-aliased colour). Depth, points and patch ids are
  // always those of the ray through the pixel centre.
  int samples_per_side = 1;
  Eigen::Vector3d background = Eigen::Vector3d::Zero();  // colour of samples that hit nothing

  // Throws InputError for samples_per_side outside [1, 16].
  void Check() const;
};

struct RayCastImage {
  Image rgb;               // [H, W, 3] linear colour in [0, 1]
  Image depth;             // [H, W, 1] view-space z of the centre ray's hit, metres; 0: no hit
  Image points_in_scene;   // [H, W, 3] the centre ray's hit point, scene frame, metres; 0: no hit
  std::vector<int> patch;  // [H, W] patch index of the centre ray's hit; -1: none
};

// The view from world_from_cam (OpenCV axes, scene frame = world) through a
// pinhole camera (pixel centres at integer + 0.5).
RayCastImage RayCastView(const SyntheticScene& scene,
                         const Pose& world_from_cam,
                         const Intrinsics& camera,
                         const RayCastOptions& options = {});

}  // namespace posecompass
