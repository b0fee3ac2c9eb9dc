// Per-tile front-to-back blending, L::kWidth pixels of a tile row per step.
//
// Tile independence: a Gaussian is evaluated exactly at the pixels of its
// bounding box (lanes outside it are masked), in the global depth order, with
// the same arithmetic in every lane; the tile grid only decides which pixels
// share a loop, never which (Gaussian, pixel) pairs are evaluated or how.
#include <algorithm>

#include "posecompass/render/frame_kernels.h"
#include "posecompass/render/simd.h"

namespace posecompass::render_internal {
namespace {

constexpr float kMaxAlpha = 0.99f;
constexpr float kMinAlpha = 1.0f / 255.0f;
constexpr float kMinTransmittance = 1e-4f;

// State planes in TileScratch::state.
enum Plane { kT, kR, kG, kB, kD, kPlaneCount };

template <class L>
inline typename L::M MaskFromBits(std::uint32_t bits);

template <>
inline bool MaskFromBits<simd::ScalarLanes>(std::uint32_t bits) {
  return (bits & 1u) != 0;
}
#if defined(__AVX2__) && defined(__FMA__)
template <>
inline __m256 MaskFromBits<simd::Avx2Lanes>(std::uint32_t bits) {
  const __m256i lane_bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
  const __m256i set = _mm256_and_si256(_mm256_set1_epi32(static_cast<int>(bits)), lane_bits);
  return _mm256_castsi256_ps(_mm256_cmpeq_epi32(set, lane_bits));
}
#endif
#if defined(__AVX512F__)
template <>
inline __mmask16 MaskFromBits<simd::Avx512Lanes>(std::uint32_t bits) {
  return static_cast<__mmask16>(bits);
}
#endif

template <class L>
std::uint64_t Blend(const TileGrid& grid,
                    int tile,
                    const ProjectedGaussian* sorted,
                    const std::uint32_t* entries,
                    size_t count,
                    const float background[3],
                    TileScratch& scratch,
                    Image* rgb,
                    Image* alpha_image,
                    Image* depth_image) {
  using F = typename L::F;
  using M = typename L::M;
  constexpr int kW = L::kWidth;
  const int x0 = (tile % grid.tiles_x) * grid.tile_width;
  const int y0 = (tile / grid.tiles_x) * grid.tile_height;
  const int width = std::min(grid.tile_width, grid.width - x0);
  const int height = std::min(grid.tile_height, grid.height - y0);
  const int groups_per_row = (width + kW - 1) / kW;
  const int groups = groups_per_row * height;

  scratch.state.resize(static_cast<size_t>(kPlaneCount) * groups * kW);
  scratch.done.resize(static_cast<size_t>(groups));
  scratch.row_alive.resize(static_cast<size_t>(height));
  scratch.pixel_x.resize(static_cast<size_t>(groups_per_row) * kW);
  float* const state = scratch.state.data();
  const size_t plane = static_cast<size_t>(groups) * kW;
  for (size_t i = 0; i < plane; ++i) {
    state[kT * plane + i] = 1.0f;
    state[kR * plane + i] = 0.0f;
    state[kG * plane + i] = 0.0f;
    state[kB * plane + i] = 0.0f;
    state[kD * plane + i] = 0.0f;
  }
  for (int gx = 0; gx < groups_per_row; ++gx) {
    const int valid = std::min(kW, width - gx * kW);
    const std::uint32_t invalid_bits = ((1u << kW) - 1u) & ~L::Bits(L::FirstN(valid));
    for (int r = 0; r < height; ++r) scratch.done[r * groups_per_row + gx] = invalid_bits;
    L::Store(&scratch.pixel_x[static_cast<size_t>(gx) * kW],
             L::Add(L::Set(static_cast<float>(x0 + gx * kW) + 0.5f), L::Iota()));
  }
  std::fill(scratch.row_alive.begin(), scratch.row_alive.end(), width);
  int alive = width * height;

  const F max_alpha = L::Set(kMaxAlpha), min_alpha = L::Set(kMinAlpha);
  const F min_transmittance = L::Set(kMinTransmittance);
  const F zero = L::Set(0.0f), one = L::Set(1.0f);
  std::uint64_t blends = 0;
  const int x_last = x0 + width - 1, y_last = y0 + height - 1;

  for (size_t e = 0; e < count && alive > 0; ++e) {
    const ProjectedGaussian& g = sorted[entries[e]];
    const int row_begin = std::max(g.y_min, y0) - y0;
    const int row_end = std::min(g.y_max, y_last) - y0;
    const int group_begin = (std::max(g.x_min, x0) - x0) / kW;
    const int group_end = (std::min(g.x_max, x_last) - x0) / kW;
    const F mean_x = L::Set(g.mean_x);
    const F conic_a = L::Set(g.conic_a);
    const F opacity = L::Set(g.opacity);
    const F min_power = L::Set(g.min_power);
    const F box_lo = L::Set(static_cast<float>(g.x_min) + 0.5f);
    const F box_hi = L::Set(static_cast<float>(g.x_max) + 0.5f);
    const F red = L::Set(g.color[0]), green = L::Set(g.color[1]), blue = L::Set(g.color[2]);
    const F depth = L::Set(g.depth);
    for (int r = row_begin; r <= row_end; ++r) {
      if (scratch.row_alive[r] == 0) continue;
      const float dy = g.mean_y - (static_cast<float>(y0 + r) + 0.5f);
      const F b_dy = L::Set(g.conic_b * dy);
      const F c_dy2 = L::Set((g.conic_c * dy) * dy);
      for (int gx = group_begin; gx <= group_end; ++gx) {
        const int group = r * groups_per_row + gx;
        const F pixel_x = L::Load(&scratch.pixel_x[static_cast<size_t>(gx) * kW]);
        const F dx = L::Sub(mean_x, pixel_x);
        const F power = L::Fma(dx, L::Fma(conic_a, dx, b_dy), c_dy2);
        const M in_box = L::And(L::Ge(pixel_x, box_lo), L::Le(pixel_x, box_hi));
        const M done = MaskFromBits<L>(scratch.done[group]);
        M active = L::AndNot(L::And(in_box, L::Ge(power, min_power)), done);
        if (!L::Any(active)) continue;
        const F alpha = L::Min(max_alpha, L::Mul(opacity, simd::Exp<L>(power)));
        active = L::And(active, L::And(L::Ge(alpha, min_alpha), L::Le(power, zero)));
        if (!L::Any(active)) continue;

        float* const t_ptr = state + kT * plane + static_cast<size_t>(group) * kW;
        const F t = L::Load(t_ptr);
        const F next_t = L::Mul(t, L::Sub(one, alpha));
        const M stop = L::And(active, L::Lt(next_t, min_transmittance));
        const M blend = L::AndNot(active, stop);
        const F weight = L::Mul(alpha, t);
        float* const r_ptr = state + kR * plane + static_cast<size_t>(group) * kW;
        float* const g_ptr = state + kG * plane + static_cast<size_t>(group) * kW;
        float* const b_ptr = state + kB * plane + static_cast<size_t>(group) * kW;
        float* const d_ptr = state + kD * plane + static_cast<size_t>(group) * kW;
        const F cr = L::Load(r_ptr), cg = L::Load(g_ptr), cb = L::Load(b_ptr), cd = L::Load(d_ptr);
        L::Store(r_ptr, L::Select(blend, L::Fma(red, weight, cr), cr));
        L::Store(g_ptr, L::Select(blend, L::Fma(green, weight, cg), cg));
        L::Store(b_ptr, L::Select(blend, L::Fma(blue, weight, cb), cb));
        L::Store(d_ptr, L::Select(blend, L::Fma(depth, weight, cd), cd));
        L::Store(t_ptr, L::Select(blend, next_t, t));
        blends += static_cast<std::uint64_t>(L::Count(blend));
        if (L::Any(stop)) {
          scratch.done[group] |= L::Bits(stop);
          const int stopped = L::Count(stop);
          scratch.row_alive[r] -= stopped;
          alive -= stopped;
        }
      }
    }
  }

  for (int r = 0; r < height; ++r) {
    const int y = y0 + r;
    for (int c = 0; c < width; ++c) {
      const size_t i = static_cast<size_t>(r * groups_per_row) * kW + c;
      const float t = state[kT * plane + i];
      const int x = x0 + c;
      rgb->at(x, y, 0) = state[kR * plane + i] + t * background[0];
      rgb->at(x, y, 1) = state[kG * plane + i] + t * background[1];
      rgb->at(x, y, 2) = state[kB * plane + i] + t * background[2];
      const float coverage = 1.0f - t;
      alpha_image->at(x, y) = coverage;
      depth_image->at(x, y) = state[kD * plane + i] / std::max(coverage, 1e-10f);
    }
  }
  return blends;
}

}  // namespace

size_t TileScratch::Bytes() const {
  return state.capacity() * sizeof(float) + done.capacity() * sizeof(std::uint32_t) +
         row_alive.capacity() * sizeof(int) + pixel_x.capacity() * sizeof(float);
}

BlendFn BlendKernel(SimdLevel level) {
  switch (level) {
#if defined(__AVX512F__)
    case SimdLevel::kAvx512:
      return &Blend<simd::Avx512Lanes>;
#endif
#if defined(__AVX2__) && defined(__FMA__)
    case SimdLevel::kAvx2:
      return &Blend<simd::Avx2Lanes>;
#endif
    default:
      return &Blend<simd::ScalarLanes>;
  }
}

}  // namespace posecompass::render_internal
