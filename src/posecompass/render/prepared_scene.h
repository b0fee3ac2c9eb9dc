// A Gaussian scene activated once for rendering (DESIGN §6 "Load"): scales
// exponentiated, opacities through the sigmoid, rotations normalised, the 3D
// covariances R S^2 R^T formed, and Gaussians that can never reach the blend
// threshold (opacity < 1/255) dropped. Stored as padded structure-of-arrays so
// the per-frame projection reads contiguous lanes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "posecompass/scene/gaussians.h"

namespace posecompass {

class PreparedScene {
 public:
  // Arrays are padded to a multiple of this many Gaussians; padding lanes have
  // opacity 0 and are never drawn.
  static constexpr size_t kPadding = 64;

  PreparedScene() = default;
  // Activates `scene`. Throws InputError if its arrays have inconsistent sizes
  // or sh_degree is outside 0..3. A rotation of zero norm counts as identity.
  explicit PreparedScene(const GaussianScene& scene);

  // Gaussians kept (opacity >= 1/255), in their scene order.
  size_t size() const { return count_; }
  // size() rounded up to kPadding: the length of every array below.
  size_t padded_size() const { return padded_; }
  // Gaussians in the source scene (kept + dropped).
  size_t source_size() const { return source_size_; }
  int sh_degree() const { return sh_degree_; }
  int sh_coefficients() const { return (sh_degree_ + 1) * (sh_degree_ + 1); }

  // [padded_size()] each, scene frame.
  const float* x() const { return x_.data(); }
  const float* y() const { return y_.data(); }
  const float* z() const { return z_.data(); }
  // 3D covariance entries, [padded_size()] each, scene units squared.
  const float* cov_xx() const { return cov_[0].data(); }
  const float* cov_xy() const { return cov_[1].data(); }
  const float* cov_xz() const { return cov_[2].data(); }
  const float* cov_yy() const { return cov_[3].data(); }
  const float* cov_yz() const { return cov_[4].data(); }
  const float* cov_zz() const { return cov_[5].data(); }
  // Opacity in [1/255, 1], [padded_size()].
  const float* opacity() const { return opacity_.data(); }
  // ln(255 * opacity) >= 0: alpha >= 1/255 needs power >= -log_255_opacity.
  const float* log_255_opacity() const { return log_255_opacity_.data(); }
  // SH coefficient k of channel c: sh(k, c)[i], [padded_size()].
  const float* sh(int k, int c) const {
    return sh_.data() + (static_cast<size_t>(k) * 3 + static_cast<size_t>(c)) * padded_;
  }
  // Index in the source scene of kept Gaussian i, [size()].
  const std::vector<std::uint32_t>& source_index() const { return source_index_; }

  // Bytes held by the arrays.
  size_t MemoryBytes() const;

 private:
  size_t count_ = 0;
  size_t padded_ = 0;
  size_t source_size_ = 0;
  int sh_degree_ = 0;
  std::vector<float> x_, y_, z_;
  std::vector<float> cov_[6];
  std::vector<float> opacity_;
  std::vector<float> log_255_opacity_;
  std::vector<float> sh_;  // [K, 3, padded]
  std::vector<std::uint32_t> source_index_;
};

}  // namespace posecompass
