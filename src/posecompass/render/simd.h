// Lane abstractions for the renderer's kernels: the same kernel source is
// instantiated for 1 (scalar), 8 (AVX2) and 16 (AVX-512) float lanes.
//
// Every operation is an exactly rounded IEEE operation (add, sub, mul, div,
// sqrt, fused multiply-add, min/max, round), so a value computed in lane k of
// a vector kernel has the same bits as the scalar kernel computing it alone.
// The render module is compiled with -ffp-contract=off: fused multiply-adds
// appear only where the code asks for them (Fma), identically in every
// instantiation.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

#if defined(__AVX2__) || defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace posecompass::simd {

// One float lane in plain C++: the portable reference for the vector kernels.
struct ScalarLanes {
  static constexpr int kWidth = 1;
  // The lanes as a block of pixels: lane = y * kBlockWidth + x.
  static constexpr int kBlockWidth = 1;
  static constexpr int kBlockHeight = 1;
  using F = float;
  using M = bool;

  using I = std::int32_t;

  static F Set(float v) { return v; }
  static F Load(const float* p) { return *p; }
  static I SetI(std::int32_t v) { return v; }
  static I LoadI(const std::int32_t* p) { return *p; }
  static void StoreI(std::int32_t* p, I v) { *p = v; }
  static I IotaI() { return 0; }
  // lo <= v <= hi.
  static M InRange(I v, std::int32_t lo, std::int32_t hi) { return v >= lo && v <= hi; }
  static void Store(float* p, F v) { *p = v; }
  // 0, 1, ..., kWidth - 1.
  static F Iota() { return 0.0f; }
  // Column and row of each lane within its pixel block.
  static F LaneX() { return 0.0f; }
  static F LaneY() { return 0.0f; }

  static F Add(F a, F b) { return a + b; }
  static F Sub(F a, F b) { return a - b; }
  static F Mul(F a, F b) { return a * b; }
  static F Div(F a, F b) { return a / b; }
  // a * b + c with one rounding.
  static F Fma(F a, F b, F c) { return std::fma(a, b, c); }
  // The SSE/AVX semantics: the second operand when either is NaN.
  static F Min(F a, F b) { return a < b ? a : b; }
  static F Max(F a, F b) { return a > b ? a : b; }
  static F Sqrt(F a) { return std::sqrt(a); }
  // Round half to even (the default rounding mode).
  static F Round(F a) { return std::nearbyint(a); }
  static F Floor(F a) { return std::floor(a); }
  static F Ceil(F a) { return std::ceil(a); }
  // 2^n for integral n in [-126, 127].
  static F Pow2(F n) {
    const std::uint32_t bits = static_cast<std::uint32_t>(static_cast<int>(n) + 127) << 23;
    float result;
    std::memcpy(&result, &bits, sizeof(result));
    return result;
  }

  // Ordered comparisons: false when either operand is NaN.
  static M Lt(F a, F b) { return a < b; }
  static M Le(F a, F b) { return a <= b; }
  static M Gt(F a, F b) { return a > b; }
  static M Ge(F a, F b) { return a >= b; }
  static M And(M a, M b) { return a && b; }
  static M Or(M a, M b) { return a || b; }
  // a and not b.
  static M AndNot(M a, M b) { return a && !b; }
  static M AllTrue() { return true; }
  static M None() { return false; }
  // Lanes 0 .. n-1 set (n clamped to [0, kWidth]).
  static M FirstN(int n) { return n > 0; }
  static F Select(M m, F if_true, F if_false) { return m ? if_true : if_false; }
  static bool Any(M m) { return m; }
  static int Count(M m) { return m ? 1 : 0; }
  static std::uint32_t Bits(M m) { return m ? 1u : 0u; }
};

#if defined(__AVX2__) && defined(__FMA__)
// Eight lanes in a 256-bit register; masks are all-ones / all-zeros lanes.
struct Avx2Lanes {
  static constexpr int kWidth = 8;
  static constexpr int kBlockWidth = 4;
  static constexpr int kBlockHeight = 2;
  using F = __m256;
  using M = __m256;

  using I = __m256i;

  static F Set(float v) { return _mm256_set1_ps(v); }
  static F Load(const float* p) { return _mm256_loadu_ps(p); }
  static I SetI(std::int32_t v) { return _mm256_set1_epi32(v); }
  static I LoadI(const std::int32_t* p) {
    return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
  }
  static void StoreI(std::int32_t* p, I v) {
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), v);
  }
  static I IotaI() { return _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7); }
  // lo <= v <= hi (lo > INT_MIN, hi < INT_MAX).
  static M InRange(I v, std::int32_t lo, std::int32_t hi) {
    const __m256i above = _mm256_cmpgt_epi32(v, _mm256_set1_epi32(lo - 1));
    const __m256i below = _mm256_cmpgt_epi32(_mm256_set1_epi32(hi + 1), v);
    return _mm256_castsi256_ps(_mm256_and_si256(above, below));
  }
  static void Store(float* p, F v) { _mm256_storeu_ps(p, v); }
  static F Iota() { return _mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7); }
  static F LaneX() { return _mm256_setr_ps(0, 1, 2, 3, 0, 1, 2, 3); }
  static F LaneY() { return _mm256_setr_ps(0, 0, 0, 0, 1, 1, 1, 1); }

  static F Add(F a, F b) { return _mm256_add_ps(a, b); }
  static F Sub(F a, F b) { return _mm256_sub_ps(a, b); }
  static F Mul(F a, F b) { return _mm256_mul_ps(a, b); }
  static F Div(F a, F b) { return _mm256_div_ps(a, b); }
  static F Fma(F a, F b, F c) { return _mm256_fmadd_ps(a, b, c); }
  static F Min(F a, F b) { return _mm256_min_ps(a, b); }
  static F Max(F a, F b) { return _mm256_max_ps(a, b); }
  static F Sqrt(F a) { return _mm256_sqrt_ps(a); }
  static F Round(F a) { return _mm256_round_ps(a, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC); }
  static F Floor(F a) { return _mm256_round_ps(a, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC); }
  static F Ceil(F a) { return _mm256_round_ps(a, _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC); }
  static F Pow2(F n) {
    const __m256i e = _mm256_add_epi32(_mm256_cvtps_epi32(n), _mm256_set1_epi32(127));
    return _mm256_castsi256_ps(_mm256_slli_epi32(e, 23));
  }

  static M Lt(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_LT_OQ); }
  static M Le(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_LE_OQ); }
  static M Gt(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_GT_OQ); }
  static M Ge(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_GE_OQ); }
  static M And(M a, M b) { return _mm256_and_ps(a, b); }
  static M Or(M a, M b) { return _mm256_or_ps(a, b); }
  static M AndNot(M a, M b) { return _mm256_andnot_ps(b, a); }
  static M AllTrue() { return _mm256_castsi256_ps(_mm256_set1_epi32(-1)); }
  static M None() { return _mm256_setzero_ps(); }
  static M FirstN(int n) {
    return _mm256_castsi256_ps(
        _mm256_cmpgt_epi32(_mm256_set1_epi32(n), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)));
  }
  static F Select(M m, F if_true, F if_false) { return _mm256_blendv_ps(if_false, if_true, m); }
  static bool Any(M m) { return _mm256_movemask_ps(m) != 0; }
  static int Count(M m) { return __builtin_popcount(static_cast<unsigned>(_mm256_movemask_ps(m))); }
  static std::uint32_t Bits(M m) { return static_cast<std::uint32_t>(_mm256_movemask_ps(m)); }
};
#endif

#if defined(__AVX512F__)
// Sixteen lanes in a 512-bit register; masks are k-registers.
struct Avx512Lanes {
  static constexpr int kWidth = 16;
  static constexpr int kBlockWidth = 4;
  static constexpr int kBlockHeight = 4;
  using F = __m512;
  using M = __mmask16;

  using I = __m512i;

  static F Set(float v) { return _mm512_set1_ps(v); }
  static F Load(const float* p) { return _mm512_loadu_ps(p); }
  static I SetI(std::int32_t v) { return _mm512_set1_epi32(v); }
  static I LoadI(const std::int32_t* p) { return _mm512_loadu_si512(p); }
  static void StoreI(std::int32_t* p, I v) { _mm512_storeu_si512(p, v); }
  static I IotaI() {
    return _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  }
  static M InRange(I v, std::int32_t lo, std::int32_t hi) {
    return _mm512_mask_cmple_epi32_mask(
        _mm512_cmpge_epi32_mask(v, _mm512_set1_epi32(lo)), v, _mm512_set1_epi32(hi));
  }
  static void Store(float* p, F v) { _mm512_storeu_ps(p, v); }
  static F Iota() { return _mm512_setr_ps(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15); }
  static F LaneX() { return _mm512_setr_ps(0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3); }
  static F LaneY() { return _mm512_setr_ps(0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3); }

  static F Add(F a, F b) { return _mm512_add_ps(a, b); }
  static F Sub(F a, F b) { return _mm512_sub_ps(a, b); }
  static F Mul(F a, F b) { return _mm512_mul_ps(a, b); }
  static F Div(F a, F b) { return _mm512_div_ps(a, b); }
  static F Fma(F a, F b, F c) { return _mm512_fmadd_ps(a, b, c); }
  static F Min(F a, F b) { return _mm512_min_ps(a, b); }
  static F Max(F a, F b) { return _mm512_max_ps(a, b); }
  static F Sqrt(F a) { return _mm512_sqrt_ps(a); }
  static F Round(F a) {
    return _mm512_roundscale_ps(a, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  }
  static F Floor(F a) { return _mm512_roundscale_ps(a, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC); }
  static F Ceil(F a) { return _mm512_roundscale_ps(a, _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC); }
  static F Pow2(F n) {
    const __m512i e = _mm512_add_epi32(_mm512_cvtps_epi32(n), _mm512_set1_epi32(127));
    return _mm512_castsi512_ps(_mm512_slli_epi32(e, 23));
  }

  static M Lt(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_LT_OQ); }
  static M Le(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_LE_OQ); }
  static M Gt(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_GT_OQ); }
  static M Ge(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_GE_OQ); }
  static M And(M a, M b) { return static_cast<M>(a & b); }
  static M Or(M a, M b) { return static_cast<M>(a | b); }
  static M AndNot(M a, M b) { return static_cast<M>(a & ~b); }
  static M AllTrue() { return static_cast<M>(0xFFFF); }
  static M None() { return 0; }
  static M FirstN(int n) {
    if (n <= 0) return 0;
    if (n >= 16) return static_cast<M>(0xFFFF);
    return static_cast<M>((1u << n) - 1u);
  }
  static F Select(M m, F if_true, F if_false) { return _mm512_mask_blend_ps(m, if_false, if_true); }
  static bool Any(M m) { return m != 0; }
  static int Count(M m) { return __builtin_popcount(static_cast<unsigned>(m)); }
  static std::uint32_t Bits(M m) { return m; }
};
#endif

// exp(x) for float lanes, within about 2e-7 relative of the exact value for x in
// [-87, 88] (x is clamped to that range). The renderer's only exponential in
// the per-pixel path, so every kernel and tile layout uses the same function.
// Range reduction x = n ln2 + r with |r| <= ln2 / 2 (ln2 split in two parts),
// then a degree-7 Taylor polynomial of exp(r) (truncation below 6e-9).
template <class L>
inline typename L::F Exp(typename L::F x) {
  using F = typename L::F;
  constexpr float kLog2e = 1.44269504088896341f;
  constexpr float kLn2Hi = 0.693145751953125f;      // ln 2 rounded to 16 bits
  constexpr float kLn2Lo = 1.428606765330187e-06f;  // ln 2 - kLn2Hi
  x = L::Min(L::Max(x, L::Set(-87.0f)), L::Set(88.0f));
  const F n = L::Round(L::Mul(x, L::Set(kLog2e)));
  F r = L::Fma(n, L::Set(-kLn2Hi), x);
  r = L::Fma(n, L::Set(-kLn2Lo), r);
  F p = L::Set(1.0f / 5040.0f);
  p = L::Fma(p, r, L::Set(1.0f / 720.0f));
  p = L::Fma(p, r, L::Set(1.0f / 120.0f));
  p = L::Fma(p, r, L::Set(1.0f / 24.0f));
  p = L::Fma(p, r, L::Set(1.0f / 6.0f));
  p = L::Fma(p, r, L::Set(0.5f));
  p = L::Fma(p, r, L::Set(1.0f));
  p = L::Fma(p, r, L::Set(1.0f));
  return L::Mul(p, L::Pow2(n));
}

// The scalar form of Exp, for code outside the kernels that must agree with them.
inline float FastExp(float x) { return Exp<ScalarLanes>(x); }

}  // namespace posecompass::simd
