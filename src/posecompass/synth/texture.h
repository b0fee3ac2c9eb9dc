// Colour textures for the surfaces of a synthetic scene. A texture is looked up
// at a surface point given both in patch coordinates (u, v) and in the scene
// frame, so it can be a pattern painted on the patch (tiles, stripes, noise) or
// a function of the 3D point (the colour-coded toy room).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>

namespace posecompass {

// A point on a patch where its texture is looked up.
struct SurfacePoint {
  double u = 0.0;  // distance along the patch's u axis from its origin, metres
  double v = 0.0;  // distance along its v axis
  Eigen::Vector3d p_in_scene = Eigen::Vector3d::Zero();  // the point, scene frame, metres
};

// Linear RGB in [0, 1] at a surface point. Double precision so that analytic
// colours (ray casting averages several samples) keep every bit; the textures
// below compute in float and return exact float values.
using Texture = std::function<Eigen::Vector3d(const SurfacePoint& point)>;

// A multi-octave value-noise texture over (u, v) (rich in gradients and grey
// levels) with a base colour; `feature_size` in metres; deterministic in the seed.
Texture NoiseTexture(const Eigen::Vector3f& base_color, double feature_size, uint64_t seed);

// A flat colour.
Texture UniformTexture(const Eigen::Vector3f& color);

// Square tiles of `size` metres over (u, v) in two colours alternating like a
// chessboard, with darker grout (0.35 * a) along the lines: repetitive texture.
Texture TileTexture(const Eigen::Vector3f& a, const Eigen::Vector3f& b, double size);

// Stripes across u of period `period` metres, half a then half b: repetitive
// along one direction only.
Texture StripeTexture(const Eigen::Vector3f& a, const Eigen::Vector3f& b, double period);

// Value noise in [0, 1] at (x, y): smoothstep interpolation of hashed lattice
// values (one octave of NoiseTexture).
double ValueNoise(double x, double y, uint64_t seed);

}  // namespace posecompass
