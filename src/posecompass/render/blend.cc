// Per-tile front-to-back blending, one block of L::kBlockWidth x
// L::kBlockHeight pixels (one SIMD register) per step.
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

// A block's state in TileScratch::state: five registers, one after another.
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

// One Gaussian's values broadcast to every lane.
template <class L>
struct Splat {
  using F = typename L::F;
  explicit Splat(const ProjectedGaussian& g)
      : mean_x(L::Set(g.mean_x)),
        mean_y(L::Set(g.mean_y)),
        conic_a(L::Set(g.conic_a)),
        conic_b(L::Set(g.conic_b)),
        conic_c(L::Set(g.conic_c)),
        min_power(L::Set(g.min_power)),
        x_min(g.x_min),
        x_max(g.x_max),
        y_min(g.y_min),
        y_max(g.y_max) {}
  F mean_x, mean_y, conic_a, conic_b, conic_c, min_power;
  std::int32_t x_min, x_max, y_min, y_max;
};

// The terms of the power shared by a row of blocks.
template <class L>
struct RowTerms {
  typename L::F b_dy, c_dy2;
  typename L::M in_rows;
};

template <class L>
inline RowTerms<L> MakeRowTerms(const Splat<L>& s, const float* pixel_y, const std::int32_t* row) {
  const typename L::F dy = L::Sub(s.mean_y, L::Load(pixel_y));
  return {L::Mul(s.conic_b, dy),
          L::Mul(L::Mul(s.conic_c, dy), dy),
          L::InRange(L::LoadI(row), s.y_min, s.y_max)};
}

// The candidate lanes of a block: inside the box, not done, power at least
// min_power; writes the power.
template <class L>
inline typename L::M Candidates(const Splat<L>& s,
                                const RowTerms<L>& row,
                                const float* pixel_x,
                                const std::int32_t* column,
                                std::uint32_t done_bits,
                                typename L::F* power) {
  const typename L::F dx = L::Sub(s.mean_x, L::Load(pixel_x));
  *power = L::Fma(dx, L::Fma(s.conic_a, dx, row.b_dy), row.c_dy2);
  const typename L::M in_box = L::And(row.in_rows, L::InRange(L::LoadI(column), s.x_min, s.x_max));
  return L::AndNot(L::And(in_box, L::Ge(*power, s.min_power)), MaskFromBits<L>(done_bits));
}

// Per-tile blend counters.
struct Tally {
  std::uint64_t blends = 0;
  int alive = 0;  // pixels still blending
};

// Composites the Gaussian into the candidate lanes of one block (state: five
// registers T R G B D): alpha = min(0.99, o exp(power)); lanes below 1/255 or
// with power > 0 are skipped; a lane whose T (1 - alpha) would fall below 1e-4
// stops without blending.
template <class L>
inline void BlendBlock(const ProjectedGaussian& g,
                       typename L::M active,
                       typename L::F power,
                       float* state,
                       std::uint32_t* done,
                       Tally* tally) {
  using F = typename L::F;
  using M = typename L::M;
  constexpr int kW = L::kWidth;
  const F alpha = L::Min(L::Set(kMaxAlpha), L::Mul(L::Set(g.opacity), simd::Exp<L>(power)));
  active = L::And(active, L::And(L::Ge(alpha, L::Set(kMinAlpha)), L::Le(power, L::Set(0.0f))));
  const F t = L::Load(state + kT * kW);
  const F next_t = L::Mul(t, L::Sub(L::Set(1.0f), alpha));
  const M stop = L::And(active, L::Lt(next_t, L::Set(kMinTransmittance)));
  const M blend = L::AndNot(active, stop);
  const F weight = L::Mul(alpha, t);
  const F cr = L::Load(state + kR * kW), cg = L::Load(state + kG * kW);
  const F cb = L::Load(state + kB * kW), cd = L::Load(state + kD * kW);
  L::Store(state + kR * kW, L::Select(blend, L::Fma(L::Set(g.color[0]), weight, cr), cr));
  L::Store(state + kG * kW, L::Select(blend, L::Fma(L::Set(g.color[1]), weight, cg), cg));
  L::Store(state + kB * kW, L::Select(blend, L::Fma(L::Set(g.color[2]), weight, cb), cb));
  L::Store(state + kD * kW, L::Select(blend, L::Fma(L::Set(g.depth), weight, cd), cd));
  L::Store(state + kT * kW, L::Select(blend, next_t, t));
  tally->blends += static_cast<std::uint64_t>(L::Count(blend));
  if (L::Any(stop)) {
    *done |= L::Bits(stop);
    tally->alive -= L::Count(stop);
  }
}

// The tile's block grid, padded with one block column and row that no pixel
// uses (all lanes done), so a 2x2 step never needs a bounds check.
template <class L>
struct BlockGrid {
  static constexpr int kW = L::kWidth, kBW = L::kBlockWidth, kBH = L::kBlockHeight;

  BlockGrid(const TileGrid& grid, int tile, TileScratch& scratch) {
    x0 = (tile % grid.tiles_x) * grid.tile_width;
    y0 = (tile / grid.tiles_x) * grid.tile_height;
    width = std::min(grid.tile_width, grid.width - x0);
    height = std::min(grid.tile_height, grid.height - y0);
    blocks_x = (width + kBW - 1) / kBW;
    blocks_y = (height + kBH - 1) / kBH;
    stride = blocks_x + 1;
    const size_t blocks = static_cast<size_t>(stride) * (blocks_y + 1);
    scratch.state.resize(blocks * kPlaneCount * kW);
    scratch.done.resize(blocks);
    scratch.pixel_x.resize(static_cast<size_t>(stride) * kW);
    scratch.column.resize(static_cast<size_t>(stride) * kW);
    scratch.pixel_y.resize(static_cast<size_t>(blocks_y + 1) * kW);
    scratch.row.resize(static_cast<size_t>(blocks_y + 1) * kW);
    state = scratch.state.data();
    done = scratch.done.data();
    pixel_x = scratch.pixel_x.data();
    pixel_y = scratch.pixel_y.data();
    column = scratch.column.data();
    row = scratch.row.data();

    for (size_t b = 0; b < blocks; ++b) {
      float* const s = state + b * kPlaneCount * kW;
      L::Store(s + kT * kW, L::Set(1.0f));
      for (int p = kR; p < kPlaneCount; ++p) L::Store(s + p * kW, L::Set(0.0f));
    }
    for (int bx = 0; bx < stride; ++bx) {
      const typename L::F x = L::Add(L::Set(static_cast<float>(x0 + bx * kBW)), L::LaneX());
      L::Store(pixel_x + static_cast<size_t>(bx) * kW, L::Add(x, L::Set(0.5f)));
      StoreIntegers(x, column + static_cast<size_t>(bx) * kW);
    }
    for (int by = 0; by <= blocks_y; ++by) {
      const typename L::F y = L::Add(L::Set(static_cast<float>(y0 + by * kBH)), L::LaneY());
      L::Store(pixel_y + static_cast<size_t>(by) * kW, L::Add(y, L::Set(0.5f)));
      StoreIntegers(y, row + static_cast<size_t>(by) * kW);
    }
    // Lanes outside the tile start done.
    const typename L::F x_end = L::Set(static_cast<float>(x0 + width));
    const typename L::F y_end = L::Set(static_cast<float>(y0 + height));
    for (int by = 0; by <= blocks_y; ++by) {
      const typename L::M in_rows = L::Lt(L::Load(pixel_y + static_cast<size_t>(by) * kW), y_end);
      for (int bx = 0; bx < stride; ++bx) {
        const typename L::M inside =
            L::And(in_rows, L::Lt(L::Load(pixel_x + static_cast<size_t>(bx) * kW), x_end));
        done[static_cast<size_t>(by) * stride + bx] = kAllLanes & ~L::Bits(inside);
      }
    }
  }

  static void StoreIntegers(typename L::F v, std::int32_t* out) {
    alignas(64) float lanes[kW];
    L::Store(lanes, v);
    for (int k = 0; k < kW; ++k) out[k] = static_cast<std::int32_t>(lanes[k]);
  }
  float* BlockState(size_t block) const { return state + block * kPlaneCount * kW; }

  static constexpr std::uint32_t kAllLanes = (1u << kW) - 1u;
  int x0, y0, width, height, blocks_x, blocks_y, stride;
  float* state;
  std::uint32_t* done;
  float* pixel_x;
  float* pixel_y;
  std::int32_t* column;
  std::int32_t* row;
};

// Writes C + T * background, 1 - T and D / max(1 - T, 1e-10) of the tile.
template <class L>
void WriteTile(const BlockGrid<L>& b,
               const float background[3],
               Image* rgb,
               Image* alpha_image,
               Image* depth_image) {
  using F = typename L::F;
  constexpr int kW = L::kWidth, kBW = L::kBlockWidth, kBH = L::kBlockHeight;
  const F bg_r = L::Set(background[0]), bg_g = L::Set(background[1]), bg_b = L::Set(background[2]);
  for (int by = 0; by < b.blocks_y; ++by) {
    for (int bx = 0; bx < b.blocks_x; ++bx) {
      const float* const s = b.BlockState(static_cast<size_t>(by) * b.stride + bx);
      const F t = L::Load(s + kT * kW);
      const F coverage = L::Sub(L::Set(1.0f), t);
      alignas(64) float out[5][kW];
      L::Store(out[0], L::Add(L::Load(s + kR * kW), L::Mul(t, bg_r)));
      L::Store(out[1], L::Add(L::Load(s + kG * kW), L::Mul(t, bg_g)));
      L::Store(out[2], L::Add(L::Load(s + kB * kW), L::Mul(t, bg_b)));
      L::Store(out[3], coverage);
      L::Store(out[4], L::Div(L::Load(s + kD * kW), L::Max(coverage, L::Set(1e-10f))));
      const int columns = std::min(kBW, b.width - bx * kBW);
      const int rows = std::min(kBH, b.height - by * kBH);
      for (int ly = 0; ly < rows; ++ly) {
        const int x = b.x0 + bx * kBW, y = b.y0 + by * kBH + ly;
        float* const rgb_row = &rgb->at(x, y, 0);
        for (int lx = 0; lx < columns; ++lx) {
          for (int c = 0; c < 3; ++c) rgb_row[3 * lx + c] = out[c][ly * kBW + lx];
        }
        std::memcpy(&alpha_image->at(x, y), &out[3][ly * kBW], columns * sizeof(float));
        std::memcpy(&depth_image->at(x, y), &out[4][ly * kBW], columns * sizeof(float));
      }
    }
  }
}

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
  const BlockGrid<L> b(grid, tile, scratch);
  Tally tally;
  tally.alive = b.width * b.height;
  const int x_last = b.x0 + b.width - 1, y_last = b.y0 + b.height - 1;
  constexpr size_t kAhead = 8;
  for (size_t e = 0; e < count && tally.alive > 0; ++e) {
    if (e + kAhead < count) __builtin_prefetch(&records[indices[e + kAhead]]);
    const ProjectedGaussian& g = records[indices[e]];
    // The box clipped to the tile, in blocks.
    const unsigned bx_begin = static_cast<unsigned>(std::max(g.x_min, b.x0) - b.x0) / kBW;
    const unsigned bx_end = static_cast<unsigned>(std::min(g.x_max, x_last) - b.x0) / kBW;
    const unsigned by_begin = static_cast<unsigned>(std::max(g.y_min, b.y0) - b.y0) / kBH;
    const unsigned by_end = static_cast<unsigned>(std::min(g.y_max, y_last) - b.y0) / kBH;
    const Splat<L> s(g);

    if (bx_end <= bx_begin + 1 && by_end <= by_begin + 1) {
      // Most Gaussians of a small image: at most 2x2 blocks, evaluated without
      // data-dependent branches. A block past the box gets no candidate lanes
      // (the padding keeps it inside the arrays), so it changes nothing.
      const M has_column = bx_end > bx_begin ? L::AllTrue() : L::None();
      const M has_row = by_end > by_begin ? L::AllTrue() : L::None();
      const RowTerms<L> row0 = MakeRowTerms(s, b.pixel_y + by_begin * kW, b.row + by_begin * kW);
      const RowTerms<L> row1 =
          MakeRowTerms(s, b.pixel_y + (by_begin + 1) * kW, b.row + (by_begin + 1) * kW);
      const float* const px = b.pixel_x + bx_begin * kW;
      const std::int32_t* const column = b.column + bx_begin * kW;
      const size_t b00 = static_cast<size_t>(by_begin) * b.stride + bx_begin;
      const size_t b10 = b00 + static_cast<size_t>(b.stride);
      F p00, p01, p10, p11;
      const M a00 = Candidates(s, row0, px, column, b.done[b00], &p00);
      const M a01 =
          L::And(has_column, Candidates(s, row0, px + kW, column + kW, b.done[b00 + 1], &p01));
      const M a10 = L::And(has_row, Candidates(s, row1, px, column, b.done[b10], &p10));
      const M a11 = L::And(L::And(has_row, has_column),
                           Candidates(s, row1, px + kW, column + kW, b.done[b10 + 1], &p11));
      // A branch per block: cheaper than blending blocks without candidates.
      if (L::Any(a00)) BlendBlock<L>(g, a00, p00, b.BlockState(b00), &b.done[b00], &tally);
      if (L::Any(a01)) BlendBlock<L>(g, a01, p01, b.BlockState(b00 + 1), &b.done[b00 + 1], &tally);
      if (L::Any(a10)) BlendBlock<L>(g, a10, p10, b.BlockState(b10), &b.done[b10], &tally);
      if (L::Any(a11)) BlendBlock<L>(g, a11, p11, b.BlockState(b10 + 1), &b.done[b10 + 1], &tally);
      continue;
    }
    // Larger boxes: a block row at a time, two blocks per step so that their
    // independent arithmetic overlaps; a step's second block past the box gets
    // no candidate lanes.
    for (unsigned by = by_begin; by <= by_end; ++by) {
      const RowTerms<L> row = MakeRowTerms(s, b.pixel_y + by * kW, b.row + by * kW);
      for (unsigned bx = bx_begin; bx <= bx_end; bx += 2) {
        const size_t b0 = static_cast<size_t>(by) * b.stride + bx;
        const float* const px = b.pixel_x + bx * kW;
        const std::int32_t* const column = b.column + bx * kW;
        F p0, p1;
        const M a0 = Candidates(s, row, px, column, b.done[b0], &p0);
        const M a1 = L::And(bx + 1 <= bx_end ? L::AllTrue() : L::None(),
                            Candidates(s, row, px + kW, column + kW, b.done[b0 + 1], &p1));
        if (L::Any(a0)) BlendBlock<L>(g, a0, p0, b.BlockState(b0), &b.done[b0], &tally);
        if (L::Any(a1)) BlendBlock<L>(g, a1, p1, b.BlockState(b0 + 1), &b.done[b0 + 1], &tally);
      }
    }
  }
  WriteTile(b, background, rgb, alpha_image, depth_image);
  return tally.blends;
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
