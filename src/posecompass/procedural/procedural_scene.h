// Procedural 3DGS scenes with known structure, for tests, benchmarks and the
// demo: textured planar patches made of flat Gaussians, and the degradations a
// reconstruction suffers where its training views saw little.
#pragma once

#include <cstdint>
#include <functional>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "posecompass/scene/gaussians.h"

namespace posecompass {

// A colour texture over patch coordinates (u, v) in metres: RGB in [0, 1].
using Texture = std::function<Eigen::Vector3f(double u, double v)>;

// A multi-octave value-noise texture (rich in gradients and grey levels) with a
// base colour; deterministic in the seed.
Texture NoiseTexture(const Eigen::Vector3f& base_color, double feature_size, uint64_t seed);
// A flat colour.
Texture UniformTexture(const Eigen::Vector3f& color);

struct PatchOptions {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();   // corner of the patch, scene frame
  Eigen::Vector3d u_axis = Eigen::Vector3d::UnitX();  // unit direction of u
  Eigen::Vector3d v_axis = Eigen::Vector3d::UnitY();  // unit direction of v
  double width = 1.0;       // extent along u, scene units
  double height = 1.0;      // extent along v
  double spacing = 0.01;    // distance between Gaussian centres
  double opacity = 0.95;    // of every Gaussian
  double thickness = 0.1;   // scale along the normal as a fraction of the spacing
};

// Appends a planar patch of Gaussians (SH degree 0: colours through f_dc) to `scene`.
void AddTexturedPatch(const PatchOptions& patch, const Texture& texture, GaussianScene* scene);

// Degradations, each applied to the Gaussians whose centre satisfies `where`.
using Region = std::function<bool(const Eigen::Vector3f& position)>;
// Removes Gaussians inside blobs of radius `hole_radius` covering about `fraction` of the region.
void PunchHoles(const Region& where, double fraction, double hole_radius, uint64_t seed,
                GaussianScene* scene);
// Scales by `factor` and replaces each colour by the mean over `radius` (a blur).
void Blur(const Region& where, double factor, double radius, GaussianScene* scene);
// Multiplies opacity by `factor`.
void FadeOpacity(const Region& where, double factor, GaussianScene* scene);
// Adds `count` large, half-transparent, randomly coloured Gaussians inside the box.
void AddFloaters(const Eigen::Vector3d& box_min, const Eigen::Vector3d& box_max, int count,
                 double size, uint64_t seed, GaussianScene* scene);

}  // namespace posecompass
