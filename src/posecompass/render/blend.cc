// Per-tile front-to-back blending, L::kWidth pixels of a tile row per step.
//
// Tile independence: a Gaussian is evaluated exactly at the pixels of its
// bounding box (lanes outside it are masked), in the global depth order, with
// the same arithmetic in every lane; the tile grid only decides which pixels
// share a loop, never which (Gaussian, pixel) pairs are evaluated or how.
#include <algorithm>
#include <cstring>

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
                    const ProjectedGaussian* records,
                    const std::uint32_t* indices,
                    size_t count,
                    const float background[3],
                    TileScratch& scratch,
                    Image* rgb,
                    Image* alpha_image,
                    Image* depth_image) {
  using F = typename L::F;
  using M = typename L::M;
  constexpr int kW = L::kWidth, kBW = L::kBlockWidth, kBH = L::kBlockHeight;
  const int x0 = (tile % grid.tiles_x) * grid.tile_width;
  const int y0 = (tile / grid.tiles_x) * grid.tile_height;
  const int width = std::min(grid.tile_width, grid.width - x0);
  const int height = std::min(grid.tile_height, grid.height - y0);
  const int blocks_x = (width + kBW - 1) / kBW;
  const int blocks_y = (height + kBH - 1) / kBH;
  const int blocks = blocks_x * blocks_y;

  scratch.state.resize(static_cast<size_t>(kPlaneCount) * blocks * kW);
  scratch.done.resize(static_cast<size_t>(blocks));
  scratch.pixel_x.resize(static_cast<size_t>(blocks_x) * kW);
  scratch.pixel_y.resize(static_cast<size_t>(blocks_y) * kW);
  scratch.column.resize(static_cast<size_t>(blocks_x) * kW);
  scratch.row.resize(static_cast<size_t>(blocks_y) * kW);
  float* const state = scratch.state.data();
  std::uint32_t* const done = scratch.done.data();
  const float* const pixel_x_of = scratch.pixel_x.data();
  const float* const pixel_y_of = scratch.pixel_y.data();
  const std::int32_t* const column_of = scratch.column.data();
  const std::int32_t* const row_of = scratch.row.data();
  const size_t plane = static_cast<size_t>(blocks) * kW;
  for (size_t i = 0; i < plane; i += kW) {
    L::Store(state + kT * plane + i, L::Set(1.0f));
    L::Store(state + kR * plane + i, L::Set(0.0f));
    L::Store(state + kG * plane + i, L::Set(0.0f));
    L::Store(state + kB * plane + i, L::Set(0.0f));
    L::Store(state + kD * plane + i, L::Set(0.0f));
  }
  // Pixel centres of each block column / row, and the lanes outside the tile
  // (marked done from the start).
  for (int bx = 0; bx < blocks_x; ++bx) {
    const F column = L::Add(L::Set(static_cast<float>(x0 + bx * kBW)), L::LaneX());
    L::Store(&scratch.pixel_x[static_cast<size_t>(bx) * kW], L::Add(column, L::Set(0.5f)));
    alignas(64) float lanes[kW];
    L::Store(lanes, column);
    for (int k = 0; k < kW; ++k) {
      scratch.column[static_cast<size_t>(bx) * kW + k] = static_cast<std::int32_t>(lanes[k]);
    }
  }
  for (int by = 0; by < blocks_y; ++by) {
    const F row = L::Add(L::Set(static_cast<float>(y0 + by * kBH)), L::LaneY());
    L::Store(&scratch.pixel_y[static_cast<size_t>(by) * kW], L::Add(row, L::Set(0.5f)));
    alignas(64) float lanes[kW];
    L::Store(lanes, row);
    for (int k = 0; k < kW; ++k) {
      scratch.row[static_cast<size_t>(by) * kW + k] = static_cast<std::int32_t>(lanes[k]);
    }
  }
  const std::uint32_t all_lanes = (kW == 32) ? ~0u : ((1u << kW) - 1u);
  const F x_end = L::Set(static_cast<float>(x0 + width)), y_end = L::Set(static_cast<float>(y0 + height));
  for (int by = 0; by < blocks_y; ++by) {
    const M row_valid = L::Lt(L::Load(&scratch.pixel_y[static_cast<size_t>(by) * kW]), y_end);
    for (int bx = 0; bx < blocks_x; ++bx) {
      const M valid =
          L::And(row_valid, L::Lt(L::Load(&scratch.pixel_x[static_cast<size_t>(bx) * kW]), x_end));
      scratch.done[static_cast<size_t>(by) * blocks_x + bx] = all_lanes & ~L::Bits(valid);
    }
  }
  int alive = width * height;

  const F max_alpha = L::Set(kMaxAlpha), min_alpha = L::Set(kMinAlpha);
  const F min_transmittance = L::Set(kMinTransmittance);
  const F zero = L::Set(0.0f), one = L::Set(1.0f);
  std::uint64_t blends = 0;

  const int x_last = x0 + width - 1, y_last = y0 + height - 1;
  constexpr size_t kAhead = 8;
  for (size_t e = 0; e < count && alive > 0; ++e) {
    if (e + kAhead < count) __builtin_prefetch(&records[indices[e + kAhead]]);
    const ProjectedGaussian& g = records[indices[e]];
    // The box clipped to the tile, in blocks.
    const unsigned bx_begin = static_cast<unsigned>(std::max(g.x_min, x0) - x0) / kBW;
    const unsigned bx_end = static_cast<unsigned>(std::min(g.x_max, x_last) - x0) / kBW;
    const unsigned by_begin = static_cast<unsigned>(std::max(g.y_min, y0) - y0) / kBH;
    const unsigned by_end = static_cast<unsigned>(std::min(g.y_max, y_last) - y0) / kBH;
    const F mean_x = L::Set(g.mean_x), mean_y = L::Set(g.mean_y);
    const F conic_a = L::Set(g.conic_a), conic_b = L::Set(g.conic_b), conic_c = L::Set(g.conic_c);
    const F min_power = L::Set(g.min_power);

    // Power and candidate lanes of block (bx, by): inside the box, not done,
    // power above the skip threshold.
    struct RowTerms {
      F b_dy, c_dy2;
      M in_rows;
    };
    const auto row_terms = [&](unsigned by) {
      const F dy = L::Sub(mean_y, L::Load(pixel_y_of + static_cast<size_t>(by) * kW));
      return RowTerms{L::Mul(conic_b, dy), L::Mul(L::Mul(conic_c, dy), dy),
                      L::InRange(L::LoadI(row_of + static_cast<size_t>(by) * kW), g.y_min, g.y_max)};
    };
    const auto candidates = [&](const RowTerms& row, unsigned bx, size_t block, F* power) {
      const F dx = L::Sub(mean_x, L::Load(pixel_x_of + static_cast<size_t>(bx) * kW));
      *power = L::Fma(dx, L::Fma(conic_a, dx, row.b_dy), row.c_dy2);
      const M in_box = L::And(
          row.in_rows,
          L::InRange(L::LoadI(column_of + static_cast<size_t>(bx) * kW), g.x_min, g.x_max));
      return L::AndNot(L::And(in_box, L::Ge(*power, min_power)), MaskFromBits<L>(done[block]));
    };
    // Blends the Gaussian into the candidate lanes of one block.
    const auto blend_block = [&](size_t block, M active, F power) {
      const F alpha = L::Min(max_alpha, L::Mul(L::Set(g.opacity), simd::Exp<L>(power)));
      active = L::And(active, L::And(L::Ge(alpha, min_alpha), L::Le(power, zero)));
      float* const t_ptr = state + kT * plane + block * kW;
      const F t = L::Load(t_ptr);
      const F next_t = L::Mul(t, L::Sub(one, alpha));
      const M stop = L::And(active, L::Lt(next_t, min_transmittance));
      const M blend = L::AndNot(active, stop);
      const F weight = L::Mul(alpha, t);
      float* const r_ptr = state + kR * plane + block * kW;
      float* const g_ptr = state + kG * plane + block * kW;
      float* const b_ptr = state + kB * plane + block * kW;
      float* const d_ptr = state + kD * plane + block * kW;
      const F cr = L::Load(r_ptr), cg = L::Load(g_ptr), cb = L::Load(b_ptr), cd = L::Load(d_ptr);
      L::Store(r_ptr, L::Select(blend, L::Fma(L::Set(g.color[0]), weight, cr), cr));
      L::Store(g_ptr, L::Select(blend, L::Fma(L::Set(g.color[1]), weight, cg), cg));
      L::Store(b_ptr, L::Select(blend, L::Fma(L::Set(g.color[2]), weight, cb), cb));
      L::Store(d_ptr, L::Select(blend, L::Fma(L::Set(g.depth), weight, cd), cd));
      L::Store(t_ptr, L::Select(blend, next_t, t));
      blends += static_cast<std::uint64_t>(L::Count(blend));
      if (L::Any(stop)) {
        done[block] |= L::Bits(stop);
        alive -= L::Count(stop);
      }
    };

    if (bx_end <= bx_begin + 1 && by_end <= by_begin + 1) {
      // Most Gaussians of a small image: at most 2x2 blocks, evaluated without
      // data-dependent branches. A block past the box (or the tile) gets no
      // candidate lanes and stands in for a real one, so it changes nothing.
      const unsigned bx1 = std::min(bx_begin + 1, static_cast<unsigned>(blocks_x) - 1);
      const unsigned by1 = std::min(by_begin + 1, static_cast<unsigned>(blocks_y) - 1);
      const M has_column = bx_end > bx_begin ? L::AllTrue() : L::None();
      const M has_row = by_end > by_begin ? L::AllTrue() : L::None();
      const RowTerms row0 = row_terms(by_begin), row1 = row_terms(by1);
      const size_t b00 = static_cast<size_t>(by_begin) * blocks_x + bx_begin;
      const size_t b01 = static_cast<size_t>(by_begin) * blocks_x + bx1;
      const size_t b10 = static_cast<size_t>(by1) * blocks_x + bx_begin;
      const size_t b11 = static_cast<size_t>(by1) * blocks_x + bx1;
      F p00, p01, p10, p11;
      const M a00 = candidates(row0, bx_begin, b00, &p00);
      const M a01 = L::And(has_column, candidates(row0, bx1, b01, &p01));
      const M a10 = L::And(has_row, candidates(row1, bx_begin, b10, &p10));
      const M a11 = L::And(L::And(has_row, has_column), candidates(row1, bx1, b11, &p11));
      if (!L::Any(L::Or(L::Or(a00, a01), L::Or(a10, a11)))) continue;
      blend_block(b00, a00, p00);
      blend_block(b01, a01, p01);
      blend_block(b10, a10, p10);
      blend_block(b11, a11, p11);
      continue;
    }
    // Larger boxes: a block row at a time, two blocks per step so that their
    // independent arithmetic overlaps; a step's second block past the box
    // stands in for a real one with no candidate lanes.
    for (unsigned by = by_begin; by <= by_end; ++by) {
      const RowTerms row = row_terms(by);
      for (unsigned bx = bx_begin; bx <= bx_end; bx += 2) {
        const unsigned bx1 = std::min(bx + 1, static_cast<unsigned>(blocks_x) - 1);
        const size_t b0 = static_cast<size_t>(by) * blocks_x + bx;
        const size_t b1 = static_cast<size_t>(by) * blocks_x + bx1;
        F p0, p1;
        const M a0 = candidates(row, bx, b0, &p0);
        const M a1 = L::And(bx + 1 <= bx_end ? L::AllTrue() : L::None(),
                            candidates(row, bx1, b1, &p1));
        if (!L::Any(L::Or(a0, a1))) continue;
        blend_block(b0, a0, p0);
        blend_block(b1, a1, p1);
      }
    }
  }

  // Outputs, a block at a time: C + T * background, 1 - T, D / max(1 - T, 1e-10).
  const F bg_r = L::Set(background[0]), bg_g = L::Set(background[1]), bg_b = L::Set(background[2]);
  const F min_coverage = L::Set(1e-10f);
  for (int by = 0; by < blocks_y; ++by) {
    for (int bx = 0; bx < blocks_x; ++bx) {
      const size_t i = (static_cast<size_t>(by) * blocks_x + bx) * kW;
      const F t = L::Load(state + kT * plane + i);
      const F coverage = L::Sub(one, t);
      alignas(64) float out[5][kW];
      L::Store(out[0], L::Add(L::Load(state + kR * plane + i), L::Mul(t, bg_r)));
      L::Store(out[1], L::Add(L::Load(state + kG * plane + i), L::Mul(t, bg_g)));
      L::Store(out[2], L::Add(L::Load(state + kB * plane + i), L::Mul(t, bg_b)));
      L::Store(out[3], coverage);
      L::Store(out[4], L::Div(L::Load(state + kD * plane + i), L::Max(coverage, min_coverage)));
      const int columns = std::min(kBW, width - bx * kBW);
      const int rows = std::min(kBH, height - by * kBH);
      for (int ly = 0; ly < rows; ++ly) {
        const int y = y0 + by * kBH + ly;
        const int x = x0 + bx * kBW;
        float* const rgb_row = &rgb->at(x, y, 0);
        for (int lx = 0; lx < columns; ++lx) {
          const int lane = ly * kBW + lx;
          rgb_row[3 * lx + 0] = out[0][lane];
          rgb_row[3 * lx + 1] = out[1][lane];
          rgb_row[3 * lx + 2] = out[2][lane];
        }
        std::memcpy(&alpha_image->at(x, y), &out[3][ly * kBW], columns * sizeof(float));
        std::memcpy(&depth_image->at(x, y), &out[4][ly * kBW], columns * sizeof(float));
      }
    }
  }
  return blends;
}

}  // namespace

size_t TileScratch::Bytes() const {
  return state.capacity() * sizeof(float) + done.capacity() * sizeof(std::uint32_t) +
         (pixel_x.capacity() + pixel_y.capacity()) * sizeof(float) +
         (column.capacity() + row.capacity()) * sizeof(std::int32_t);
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
