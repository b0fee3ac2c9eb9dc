// A 3DGS model of a synthetic scene: each patch becomes a grid of flat
// Gaussians coloured by its texture.
#pragma once

#include "posecompass/scene/gaussians.h"
#include "posecompass/synth/synthetic_scene.h"

namespace posecompass {

struct SplatOptions {
  double spacing = 0.01;   // distance between Gaussian centres on a patch, metres
  double opacity = 0.95;   // of every Gaussian, in (0, 1)
  double thickness = 0.1;  // scale along the normal, as a fraction of the spacing

  // Throws InputError naming the field for a value out of range.
  void Check() const;
};

// Appends round(width / spacing) x round(height / spacing) Gaussians (at least
// one each way) at the cell centres ((a + 0.5) spacing, (b + 0.5) spacing),
// in-plane scale 0.6 spacing, rotation (u, v, normal), coloured by the texture
// there (through f_dc; higher SH coefficients zero).
void AddPatchGaussians(const TexturedPatch& patch,
                       const SplatOptions& options,
                       GaussianScene* splat);

// All patches, in order.
GaussianScene MakeGaussians(const SyntheticScene& scene, const SplatOptions& options);

}  // namespace posecompass
