// A Gaussian scene activated once for rendering (DESIGN §6 "Load"): scales
// exponentiated, opacities through the sigmoid, rotations normalised, the 3D
// covariances R S^2 R^T formed, and Gaussians that can never reach the blend
// threshold (opacity < 1/255) dropped.
//
// Stored as blocks of kBlock Gaussians, each block holding every field as
// kBlock consecutive floats ([blocks, fields, kBlock]), so the per-frame
// projection streams through one array and loads whole SIMD registers.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "posecompass/scene/gaussians.h"

namespace posecompass {

class PreparedScene {
 public:
  // Gaussians per block (the widest SIMD register), and the padding of
  // size() (a multiple of kBlock); padding Gaussians have opacity 0 and are
  // never drawn.
  static constexpr size_t kBlock = 16;
  static constexpr size_t kPadding = 64;

  // Fields of a Gaussian; the SH coefficient k of channel c is field
  // kSh + 3 k + c.
  // kX..kZ: the mean, scene frame; kCovXX..kCovZZ: Sigma, scene units
  // squared; kOpacity in [1/255, 1]; kLog255Opacity = ln(255 opacity) >= 0.
  enum Field {
    kX,
    kY,
    kZ,
    kCovXX,
    kCovXY,
    kCovXZ,
    kCovYY,
    kCovYZ,
    kCovZZ,
    kOpacity,
    kLog255Opacity,
    kSh,
  };

  PreparedScene() = default;
  // Activates `scene`. Throws InputError if its arrays have inconsistent sizes
  // or sh_degree is outside 0..3. A rotation of zero norm counts as identity.
  explicit PreparedScene(const GaussianScene& scene);

  // Gaussians kept (opacity >= 1/255), in their scene order.
  size_t size() const { return count_; }
  // size() rounded up to kPadding.
  size_t padded_size() const { return padded_; }
  // Gaussians in the source scene (kept + dropped).
  size_t source_size() const { return source_size_; }
  int sh_degree() const { return sh_degree_; }
  int sh_coefficients() const { return (sh_degree_ + 1) * (sh_degree_ + 1); }
  // Floats per Gaussian: 11 + 3 (sh_degree + 1)^2.
  int fields() const { return fields_; }

  // The values of `field` for Gaussians i, i + 1, ... up to the end of i's
  // block (i < padded_size()).
  const float* lanes(size_t i, int field) const {
    return data_[(i / kBlock) * static_cast<size_t>(fields_) + static_cast<size_t>(field)].values +
           i % kBlock;
  }
  float value(size_t i, int field) const { return *lanes(i, field); }
  static int ShField(int k, int c) { return kSh + 3 * k + c; }

  // Index in the source scene of kept Gaussian i, [size()].
  const std::vector<std::uint32_t>& source_index() const { return source_index_; }

  // Bytes held.
  size_t MemoryBytes() const;

 private:
  size_t count_ = 0;
  size_t padded_ = 0;
  size_t source_size_ = 0;
  int sh_degree_ = 0;
  int fields_ = kSh + 3;
  // One field of one block: a cache line.
  struct alignas(64) Lanes {
    float values[kBlock];
  };
  std::vector<Lanes> data_;  // [padded / kBlock, fields]
  std::vector<std::uint32_t> source_index_;
};

}  // namespace posecompass
