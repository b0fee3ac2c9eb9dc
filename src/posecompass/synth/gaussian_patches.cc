#include "posecompass/synth/gaussian_patches.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "posecompass/synth/gaussian_access.h"
#include "posecompass/util/error.h"

namespace posecompass {

using synth_internal::Logit;
using synth_internal::SetColor;

void SplatOptions::Check() const {
  PC_CHECK_INPUT(
      spacing > 0 && std::isfinite(spacing), "splat options: spacing must be > 0, not {}", spacing);
  PC_CHECK_INPUT(opacity > 0 && opacity < 1, "splat options: opacity in (0, 1), not {}", opacity);
  PC_CHECK_INPUT(thickness > 0 && std::isfinite(thickness),
                 "splat options: thickness must be > 0, not {}",
                 thickness);
}

void AddPatchGaussians(const TexturedPatch& patch,
                       const SplatOptions& options,
                       GaussianScene* splat) {
  options.Check();
  const double spacing = options.spacing;
  const int nu = std::max(1, static_cast<int>(std::lround(patch.width / spacing)));
  const int nv = std::max(1, static_cast<int>(std::lround(patch.height / spacing)));
  const Eigen::Vector3d normal = patch.u_axis.cross(patch.v_axis).normalized();
  Eigen::Matrix3d axes;
  axes << patch.u_axis.normalized(), patch.v_axis.normalized(), normal;
  const Eigen::Quaterniond rotation(axes);
  const float in_plane = static_cast<float>(std::log(0.6 * spacing));
  const float across = static_cast<float>(std::log(options.thickness * spacing));
  const float opacity_logit = Logit(options.opacity);
  const size_t k = static_cast<size_t>(splat->sh_coefficients());
  size_t i = splat->size();
  splat->Resize(i + static_cast<size_t>(nu) * nv);
  for (int a = 0; a < nu; ++a) {
    for (int b = 0; b < nv; ++b, ++i) {
      const double u = (a + 0.5) * spacing;
      const double v = (b + 0.5) * spacing;
      const Eigen::Vector3d p = patch.origin + u * patch.u_axis + v * patch.v_axis;
      for (int c = 0; c < 3; ++c) splat->positions[3 * i + c] = static_cast<float>(p[c]);
      splat->log_scales[3 * i] = in_plane;
      splat->log_scales[3 * i + 1] = in_plane;
      splat->log_scales[3 * i + 2] = across;
      splat->rotations[4 * i] = static_cast<float>(rotation.w());
      splat->rotations[4 * i + 1] = static_cast<float>(rotation.x());
      splat->rotations[4 * i + 2] = static_cast<float>(rotation.y());
      splat->rotations[4 * i + 3] = static_cast<float>(rotation.z());
      splat->opacity_logits[i] = opacity_logit;
      for (size_t c = 0; c < 3 * k; ++c) splat->sh[i * 3 * k + c] = 0.0f;
      SetColor(i, patch.texture(SurfacePoint{u, v, p}).cast<float>(), splat);
    }
  }
}

GaussianScene MakeGaussians(const SyntheticScene& scene, const SplatOptions& options) {
  GaussianScene splat;
  for (const TexturedPatch& patch : scene.patches) AddPatchGaussians(patch, options, &splat);
  return splat;
}

}  // namespace posecompass
