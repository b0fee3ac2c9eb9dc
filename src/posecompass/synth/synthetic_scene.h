// Synthetic scenes described by analytic primitives: textured planar patches,
// and the boxes, objects and room shells built from them. One description
// gives both a 3DGS model (gaussian_patches.h) and exact per-pixel colour,
// depth and scene coordinates by ray casting (ray_cast.h), so the splat and
// the ground truth always agree.
//
// A generator of random layouts is a function seed -> SyntheticScene: pick
// a shell size, a few boxes and textures with a CounterRng, then Transformed
// with a random rotation when the world frame should be arbitrary.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "posecompass/geometry/pose.h"
#include "posecompass/synth/texture.h"

namespace posecompass {

// A rectangle origin + [0, width] u_axis + [0, height] v_axis, seen from both
// sides, painted with `texture` over its (u, v) coordinates.
struct TexturedPatch {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();   // a corner, scene frame, metres
  Eigen::Vector3d u_axis = Eigen::Vector3d::UnitX();  // unit direction of u
  Eigen::Vector3d v_axis = Eigen::Vector3d::UnitY();  // unit direction of v, orthogonal to u
  double width = 1.0;                                 // extent along u, metres
  double height = 1.0;                                // extent along v, metres
  Texture texture = UniformTexture(Eigen::Vector3f(0.5f, 0.5f, 0.5f));

  // The unit normal u_axis x v_axis.
  Eigen::Vector3d Normal() const { return u_axis.cross(v_axis); }
};

struct SyntheticScene {
  // In order: Gaussians are made patch by patch, and a ray that hits two
  // patches at exactly the same distance sees the first.
  std::vector<TexturedPatch> patches;
};

// An axis-aligned box, scene frame, metres.
struct Box3d {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
};

// Appends a patch.
void AddPatch(const Eigen::Vector3d& origin,
              const Eigen::Vector3d& u_axis,
              const Eigen::Vector3d& v_axis,
              double width,
              double height,
              const Texture& texture,
              SyntheticScene* scene);

// Appends an open-bottomed box (an object standing on the floor, world z up)
// with its corner at `corner` and edges `size` along x, y, z: the sides at
// y = min, y = max, x = min, x = max, then the lid, all with one texture.
void AddBox(const Eigen::Vector3d& corner,
            const Eigen::Vector3d& size,
            const Texture& texture,
            SyntheticScene* scene);

// Appends the six faces of the room `bounds` (world z up), textures in the
// order of the faces: the walls at y = max, y = min, x = max, x = min, then
// the floor (z = min) and the ceiling (z = max). Walls run u horizontally and
// v up; floor and ceiling u along x, v along y.
void AddRoomShell(const Box3d& bounds,
                  const std::array<Texture, 6>& textures,
                  SyntheticScene* scene);

// The smallest box holding every patch corner (all zero for an empty scene).
Box3d Bounds(const SyntheticScene& scene);

// The scene moved rigidly by new_from_old: every patch's frame, with textures
// still looked up at the point's old coordinates, so the scene looks the same
// from new_from_old * world_from_cam as the original does from world_from_cam.
SyntheticScene Transformed(const SyntheticScene& scene, const Pose& new_from_old);

}  // namespace posecompass
