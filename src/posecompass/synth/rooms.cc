#include "posecompass/synth/rooms.h"

#include <cmath>

namespace posecompass {

using Eigen::Vector3d;
using Eigen::Vector3f;

SyntheticScene DemoRoom(uint64_t seed) {
  SyntheticScene room;
  AddRoomShell(Box3d{{-3.0, -3.0, 0.0}, {3.0, 3.0, 2.8}},
               {NoiseTexture({0.85f, 0.7f, 0.5f}, 0.2, seed * 8 + 1),
                TileTexture({0.8f, 0.8f, 0.75f}, {0.3f, 0.45f, 0.6f}, 0.3),
                UniformTexture({0.78f, 0.78f, 0.74f}),
                NoiseTexture({0.5f, 0.65f, 0.55f}, 0.7, seed * 8 + 2),
                TileTexture({0.55f, 0.4f, 0.3f}, {0.7f, 0.55f, 0.4f}, 0.5),
                UniformTexture({0.92f, 0.92f, 0.9f})},
               &room);
  AddBox(
      {1.4, 1.3, 0}, {0.6, 0.6, 0.8}, NoiseTexture({0.7f, 0.3f, 0.3f}, 0.08, seed * 8 + 3), &room);
  AddBox({-2.0, 0.6, 0}, {0.5, 1.0, 0.5}, UniformTexture({0.25f, 0.35f, 0.7f}), &room);
  AddBox({0.2, -2.2, 0},
         {0.9, 0.4, 1.1},
         StripeTexture({0.9f, 0.85f, 0.3f}, {0.2f, 0.2f, 0.2f}, 0.15),
         &room);
  return room;
}

SyntheticScene NoiseRoom(uint64_t seed) {
  const auto noise = [seed](const Vector3f& colour, uint64_t texture) {
    return NoiseTexture(colour, 0.25, seed * 16 + texture);
  };
  SyntheticScene room;
  AddRoomShell(Box3d{{-2.5, -2.5, 0.0}, {2.5, 2.5, 3.0}},
               {noise({0.85f, 0.7f, 0.5f}, 1),
                noise({0.5f, 0.7f, 0.85f}, 2),
                noise({0.6f, 0.85f, 0.55f}, 3),
                noise({0.85f, 0.55f, 0.7f}, 4),
                noise({0.6f, 0.6f, 0.6f}, 5),
                noise({0.9f, 0.9f, 0.85f}, 6)},
               &room);
  return room;
}

namespace {

// The colour-coded room's face: a tint and smooth sinusoids of the point, so
// opposite walls never look alike.
Texture ColourCodedTexture(const Vector3d& tint) {
  return [tint](const SurfacePoint& point) -> Vector3d {
    const Vector3d& p = point.p_in_scene;
    const double a = std::sin(1.3 * p.x() + 0.7 * p.y() + 0.4);
    const double b = std::sin(0.9 * p.z() - 1.1 * p.y() + 1.3);
    const double c = std::sin(1.7 * p.x() - 0.8 * p.z() + 2.1);
    Vector3d colour;
    for (int k = 0; k < 3; ++k) colour[k] = 0.45 * tint[k] + 0.25;
    colour += 0.15 * Vector3d(a, b, c);
    return colour.cwiseMax(0.0).cwiseMin(1.0);
  };
}

}  // namespace

SyntheticScene ColourCodedRoom() {
  SyntheticScene room;
  // Faces in AddRoomShell's order: y = max, y = min, x = max, x = min, floor, ceiling.
  AddRoomShell(Box3d{{-4.0, -3.0, -4.0}, {4.0, 3.0, 4.0}},
               {ColourCodedTexture({0.8, 0.8, 0.2}),
                ColourCodedTexture({0.3, 0.3, 0.9}),
                ColourCodedTexture({0.2, 0.8, 0.3}),
                ColourCodedTexture({0.9, 0.3, 0.2}),
                ColourCodedTexture({0.7, 0.2, 0.8}),
                ColourCodedTexture({0.2, 0.7, 0.8})},
               &room);
  return room;
}

}  // namespace posecompass
