// Per-frame preprocessing: view transform, EWA projection with graphdeco's
// clamped Jacobian and 0.3 px^2 low-pass, culling, exact alpha bounding boxes
// and SH colour, all vectorised over Gaussians.
#include <Eigen/Core>
#include <cmath>
#include <cstring>

#include "posecompass/render/frame_kernels.h"
#include "posecompass/render/simd.h"
#include "posecompass/scene/sh_basis.h"

namespace posecompass::render_internal {
namespace {

// The SH constants (scene/sh_basis.h) in float: each rounds to the float
// nearest the decimal constant, as a float literal of it would.
constexpr float kSh0 = static_cast<float>(sh::kC0);
constexpr float kSh1 = static_cast<float>(sh::kC1);
constexpr float kSh2[5] = {static_cast<float>(sh::kC2[0]),
                           static_cast<float>(sh::kC2[1]),
                           static_cast<float>(sh::kC2[2]),
                           static_cast<float>(sh::kC2[3]),
                           static_cast<float>(sh::kC2[4])};
constexpr float kSh3[7] = {static_cast<float>(sh::kC3[0]),
                           static_cast<float>(sh::kC3[1]),
                           static_cast<float>(sh::kC3[2]),
                           static_cast<float>(sh::kC3[3]),
                           static_cast<float>(sh::kC3[4]),
                           static_cast<float>(sh::kC3[5]),
                           static_cast<float>(sh::kC3[6])};

constexpr float kLowPass = 0.3f;
constexpr float kMinOpacity = 1.0f / 255.0f;
// Margins (in units of power) that make the skip test and the bounding box
// conservative against float rounding: a pixel left out of the box, or whose
// exponential is skipped, could not have reached alpha 1/255.
constexpr float kSkipMargin = 1e-3f;
constexpr float kBoxMargin = 2e-3f;
constexpr float kBoxGrowth = 1.0f + 1e-3f;

// Fields of ProjectedGaussian in order (the box as integral floats until written).
enum Field {
  kMeanX,
  kMeanY,
  kConicA,
  kConicB,
  kConicC,
  kOpacity,
  kMinPower,
  kRed,
  kGreen,
  kBlue,
  kDepth,
  kXMin,
  kXMax,
  kYMin,
  kYMax,
  kUnused,
  kFieldCount
};
static_assert(kFieldCount * sizeof(float) == sizeof(ProjectedGaussian));

// Writes the lanes set in `bits` of the record fields to out[0..], in lane order.
template <class L>
inline void EmitRecords(typename L::F (&fields)[kFieldCount],
                        std::uint32_t bits,
                        ProjectedGaussian* out) {
  constexpr int kW = L::kWidth;
  alignas(64) float staged[kFieldCount][kW];
  for (int f = 0; f < kFieldCount; ++f) L::Store(staged[f], fields[f]);
  while (bits != 0) {
    const int lane = __builtin_ctz(bits);
    bits &= bits - 1;
    float record[kFieldCount];
    for (int f = 0; f < kXMin; ++f) record[f] = staged[f][lane];
    for (int f = kXMin; f <= kYMax; ++f) {
      const std::int32_t value = static_cast<std::int32_t>(staged[f][lane]);
      std::memcpy(&record[f], &value, sizeof(value));
    }
    record[kUnused] = 0.0f;
    std::memcpy(out++, record, sizeof(record));
  }
}

#if defined(__AVX512F__)
// Sixteen lanes: a 16x16 transpose turns the field vectors into records.
template <>
inline void EmitRecords<simd::Avx512Lanes>(__m512 (&fields)[kFieldCount],
                                           std::uint32_t bits,
                                           ProjectedGaussian* out) {
  __m512 r[16], t[16];
  for (int f = 0; f < 16; ++f) r[f] = fields[f];
  for (int f = kXMin; f <= kYMax; ++f) r[f] = _mm512_castsi512_ps(_mm512_cvttps_epi32(r[f]));
  for (int i = 0; i < 8; ++i) {
    t[2 * i] = _mm512_unpacklo_ps(r[2 * i], r[2 * i + 1]);
    t[2 * i + 1] = _mm512_unpackhi_ps(r[2 * i], r[2 * i + 1]);
  }
  const auto lo = [](__m512 a, __m512 b) {
    return _mm512_castpd_ps(_mm512_unpacklo_pd(_mm512_castps_pd(a), _mm512_castps_pd(b)));
  };
  const auto hi = [](__m512 a, __m512 b) {
    return _mm512_castpd_ps(_mm512_unpackhi_pd(_mm512_castps_pd(a), _mm512_castps_pd(b)));
  };
  for (int i = 0; i < 4; ++i) {
    r[4 * i + 0] = lo(t[4 * i + 0], t[4 * i + 2]);
    r[4 * i + 1] = hi(t[4 * i + 0], t[4 * i + 2]);
    r[4 * i + 2] = lo(t[4 * i + 1], t[4 * i + 3]);
    r[4 * i + 3] = hi(t[4 * i + 1], t[4 * i + 3]);
  }
  for (int k = 0; k < 4; ++k) {
    t[k] = _mm512_shuffle_f32x4(r[k], r[4 + k], 0x88);
    t[4 + k] = _mm512_shuffle_f32x4(r[k], r[4 + k], 0xDD);
    t[8 + k] = _mm512_shuffle_f32x4(r[8 + k], r[12 + k], 0x88);
    t[12 + k] = _mm512_shuffle_f32x4(r[8 + k], r[12 + k], 0xDD);
  }
  for (int k = 0; k < 4; ++k) {
    r[k] = _mm512_shuffle_f32x4(t[k], t[8 + k], 0x88);
    r[k + 8] = _mm512_shuffle_f32x4(t[k], t[8 + k], 0xDD);
    r[k + 4] = _mm512_shuffle_f32x4(t[4 + k], t[12 + k], 0x88);
    r[k + 12] = _mm512_shuffle_f32x4(t[4 + k], t[12 + k], 0xDD);
  }
  while (bits != 0) {
    const int lane = __builtin_ctz(bits);
    bits &= bits - 1;
    _mm512_store_ps(reinterpret_cast<float*>(out++), r[lane]);
  }
}
#endif

// SH basis of degree `degree` at unit direction (x, y, z); writes (degree+1)^2 values.
template <class L>
inline void ShBasis(
    int degree, typename L::F x, typename L::F y, typename L::F z, typename L::F* basis) {
  using F = typename L::F;
  basis[0] = L::Set(kSh0);
  if (degree < 1) return;
  const F c1 = L::Set(kSh1);
  basis[1] = L::Mul(L::Set(-kSh1), y);
  basis[2] = L::Mul(c1, z);
  basis[3] = L::Mul(L::Set(-kSh1), x);
  if (degree < 2) return;
  const F xx = L::Mul(x, x), yy = L::Mul(y, y), zz = L::Mul(z, z);
  const F xy = L::Mul(x, y), yz = L::Mul(y, z), xz = L::Mul(x, z);
  const F two = L::Set(2.0f), three = L::Set(3.0f), four = L::Set(4.0f);
  basis[4] = L::Mul(L::Set(kSh2[0]), xy);
  basis[5] = L::Mul(L::Set(kSh2[1]), yz);
  basis[6] = L::Mul(L::Set(kSh2[2]), L::Sub(L::Sub(L::Mul(two, zz), xx), yy));
  basis[7] = L::Mul(L::Set(kSh2[3]), xz);
  basis[8] = L::Mul(L::Set(kSh2[4]), L::Sub(xx, yy));
  if (degree < 3) return;
  const F four_zz_xx_yy = L::Sub(L::Sub(L::Mul(four, zz), xx), yy);
  basis[9] = L::Mul(L::Mul(L::Set(kSh3[0]), y), L::Sub(L::Mul(three, xx), yy));
  basis[10] = L::Mul(L::Mul(L::Set(kSh3[1]), xy), z);
  basis[11] = L::Mul(L::Mul(L::Set(kSh3[2]), y), four_zz_xx_yy);
  basis[12] = L::Mul(L::Mul(L::Set(kSh3[3]), z),
                     L::Sub(L::Sub(L::Mul(two, zz), L::Mul(three, xx)), L::Mul(three, yy)));
  basis[13] = L::Mul(L::Mul(L::Set(kSh3[4]), x), four_zz_xx_yy);
  basis[14] = L::Mul(L::Mul(L::Set(kSh3[5]), z), L::Sub(xx, yy));
  basis[15] = L::Mul(L::Mul(L::Set(kSh3[6]), x), L::Sub(xx, L::Mul(three, yy)));
}

template <class L>
size_t Project(const PreparedScene& scene,
               const FrameCamera& cam,
               size_t begin,
               size_t end,
               ProjectedGaussian* out) {
  using F = typename L::F;
  using M = typename L::M;
  constexpr int kW = L::kWidth;
  const F r00 = L::Set(cam.rotation[0]), r01 = L::Set(cam.rotation[1]),
          r02 = L::Set(cam.rotation[2]);
  const F r10 = L::Set(cam.rotation[3]), r11 = L::Set(cam.rotation[4]),
          r12 = L::Set(cam.rotation[5]);
  const F r20 = L::Set(cam.rotation[6]), r21 = L::Set(cam.rotation[7]),
          r22 = L::Set(cam.rotation[8]);
  const F t0 = L::Set(cam.translation[0]), t1 = L::Set(cam.translation[1]),
          t2 = L::Set(cam.translation[2]);
  const F fx = L::Set(cam.fx), fy = L::Set(cam.fy), cx = L::Set(cam.cx), cy = L::Set(cam.cy);
  const F neg_fx = L::Set(-cam.fx), neg_fy = L::Set(-cam.fy);
  const F limit_x = L::Set(cam.limit_x), limit_y = L::Set(cam.limit_y);
  const F neg_limit_x = L::Set(-cam.limit_x), neg_limit_y = L::Set(-cam.limit_y);
  const F near_plane = L::Set(cam.near_plane);
  const F zero = L::Set(0.0f), one = L::Set(1.0f), half = L::Set(0.5f), neg_half = L::Set(-0.5f);
  const F low_pass = L::Set(kLowPass);
  const F last_x = L::Set(static_cast<float>(cam.width - 1));
  const F last_y = L::Set(static_cast<float>(cam.height - 1));
  const int degree = scene.sh_degree();
  const int coefficients = scene.sh_coefficients();

  size_t written = 0;
  for (size_t i = begin; i < end; i += kW) {
    // Field f of these lanes: block + f * kBlock.
    const float* const block = scene.lanes(i, 0);
    const auto field = [block](int f) { return L::Load(block + f * PreparedScene::kBlock); };
    const F opacity = field(PreparedScene::kOpacity);
    const F px = field(PreparedScene::kX), py = field(PreparedScene::kY);
    const F pz = field(PreparedScene::kZ);
    const F vz = L::Fma(r20, px, L::Fma(r21, py, L::Fma(r22, pz, t2)));
    M visible = L::And(L::Gt(vz, near_plane), L::Ge(opacity, L::Set(kMinOpacity)));
    if (!L::Any(visible)) continue;
    const F vx = L::Fma(r00, px, L::Fma(r01, py, L::Fma(r02, pz, t0)));
    const F vy = L::Fma(r10, px, L::Fma(r11, py, L::Fma(r12, pz, t1)));

    const F inv_z = L::Div(one, vz);
    const F x_over_z = L::Mul(vx, inv_z), y_over_z = L::Mul(vy, inv_z);
    const F mean_x = L::Fma(fx, x_over_z, cx), mean_y = L::Fma(fy, y_over_z, cy);

    // Jacobian at the clamped direction: [fx/z, 0, -fx tx/z^2; 0, fy/z, -fy ty/z^2]
    // with tx/z clamped, so -fx tx/z^2 = -fx (tx/z) / z.
    const F cx_over_z = L::Min(L::Max(x_over_z, neg_limit_x), limit_x);
    const F cy_over_z = L::Min(L::Max(y_over_z, neg_limit_y), limit_y);
    const F j00 = L::Mul(fx, inv_z), j11 = L::Mul(fy, inv_z);
    const F j02 = L::Mul(L::Mul(neg_fx, cx_over_z), inv_z);
    const F j12 = L::Mul(L::Mul(neg_fy, cy_over_z), inv_z);
    // T = J R_cw (2x3).
    const F a0 = L::Fma(j00, r00, L::Mul(j02, r20));
    const F a1 = L::Fma(j00, r01, L::Mul(j02, r21));
    const F a2 = L::Fma(j00, r02, L::Mul(j02, r22));
    const F b0 = L::Fma(j11, r10, L::Mul(j12, r20));
    const F b1 = L::Fma(j11, r11, L::Mul(j12, r21));
    const F b2 = L::Fma(j11, r12, L::Mul(j12, r22));
    const F sxx = field(PreparedScene::kCovXX), sxy = field(PreparedScene::kCovXY);
    const F sxz = field(PreparedScene::kCovXZ), syy = field(PreparedScene::kCovYY);
    const F syz = field(PreparedScene::kCovYZ), szz = field(PreparedScene::kCovZZ);
    // Sigma T^T, columns for rows a and b of T.
    const F sa0 = L::Fma(sxx, a0, L::Fma(sxy, a1, L::Mul(sxz, a2)));
    const F sa1 = L::Fma(sxy, a0, L::Fma(syy, a1, L::Mul(syz, a2)));
    const F sa2 = L::Fma(sxz, a0, L::Fma(syz, a1, L::Mul(szz, a2)));
    const F sb0 = L::Fma(sxx, b0, L::Fma(sxy, b1, L::Mul(sxz, b2)));
    const F sb1 = L::Fma(sxy, b0, L::Fma(syy, b1, L::Mul(syz, b2)));
    const F sb2 = L::Fma(sxz, b0, L::Fma(syz, b1, L::Mul(szz, b2)));
    const F cov_a = L::Add(L::Fma(a0, sa0, L::Fma(a1, sa1, L::Mul(a2, sa2))), low_pass);
    const F cov_b = L::Fma(b0, sa0, L::Fma(b1, sa1, L::Mul(b2, sa2)));
    const F cov_c = L::Add(L::Fma(b0, sb0, L::Fma(b1, sb1, L::Mul(b2, sb2))), low_pass);
    // det = a c - b^2 with the rounding error of b^2 recovered (Kahan).
    const F bb = L::Mul(cov_b, cov_b);
    const F bb_error = L::Fma(L::Sub(zero, cov_b), cov_b, bb);
    const F det = L::Add(L::Fma(cov_a, cov_c, L::Sub(zero, bb)), bb_error);
    visible = L::And(visible, L::Gt(det, zero));

    // The box of d^T Sigma2d^-1 d <= k2 where k2 = 2 ln(255 o) (+ margin):
    // half extents sqrt(k2 a) and sqrt(k2 c).
    const F log_255_opacity = field(PreparedScene::kLog255Opacity);
    const F k2 = L::Mul(L::Set(2.0f), L::Add(log_255_opacity, L::Set(kBoxMargin)));
    const F growth = L::Set(kBoxGrowth);
    const F extent_x = L::Mul(L::Sqrt(L::Mul(k2, cov_a)), growth);
    const F extent_y = L::Mul(L::Sqrt(L::Mul(k2, cov_c)), growth);
    const F x_min = L::Ceil(L::Sub(L::Sub(mean_x, extent_x), half));
    const F x_max = L::Floor(L::Sub(L::Add(mean_x, extent_x), half));
    const F y_min = L::Ceil(L::Sub(L::Sub(mean_y, extent_y), half));
    const F y_max = L::Floor(L::Sub(L::Add(mean_y, extent_y), half));
    visible = L::And(visible, L::And(L::Ge(x_max, zero), L::Le(x_min, last_x)));
    visible = L::And(visible, L::And(L::Ge(y_max, zero), L::Le(y_min, last_y)));
    visible = L::And(visible, L::And(L::Le(x_min, x_max), L::Le(y_min, y_max)));
    if (!L::Any(visible)) continue;

    const F inv_det = L::Div(one, det);
    F fields[kFieldCount];
    fields[kMeanX] = mean_x;
    fields[kMeanY] = mean_y;
    fields[kConicA] = L::Mul(L::Mul(neg_half, cov_c), inv_det);
    fields[kConicB] = L::Mul(cov_b, inv_det);
    fields[kConicC] = L::Mul(L::Mul(neg_half, cov_a), inv_det);
    fields[kOpacity] = opacity;
    fields[kMinPower] = L::Sub(L::Sub(zero, log_255_opacity), L::Set(kSkipMargin));
    fields[kDepth] = vz;
    fields[kXMin] = L::Max(x_min, zero);
    fields[kXMax] = L::Min(x_max, last_x);
    fields[kYMin] = L::Max(y_min, zero);
    fields[kYMax] = L::Min(y_max, last_y);
    fields[kUnused] = zero;

    // Colour from the view direction (mean - camera centre), normalised.
    const F dx = L::Sub(px, L::Set(cam.centre[0]));
    const F dy = L::Sub(py, L::Set(cam.centre[1]));
    const F dz = L::Sub(pz, L::Set(cam.centre[2]));
    const F inv_length = L::Div(one, L::Sqrt(L::Fma(dx, dx, L::Fma(dy, dy, L::Mul(dz, dz)))));
    F basis[16];
    ShBasis<L>(
        degree, L::Mul(dx, inv_length), L::Mul(dy, inv_length), L::Mul(dz, inv_length), basis);
    for (int c = 0; c < 3; ++c) {
      F sum = L::Mul(basis[0], field(PreparedScene::ShField(0, c)));
      for (int k = 1; k < coefficients; ++k) {
        sum = L::Fma(basis[k], field(PreparedScene::ShField(k, c)), sum);
      }
      fields[kRed + c] = L::Max(L::Add(sum, half), zero);
    }
    const std::uint32_t bits = L::Bits(visible);
    EmitRecords<L>(fields, bits, out + written);
    written += static_cast<size_t>(__builtin_popcount(bits));
  }
  return written;
}

}  // namespace

FrameCamera MakeFrameCamera(const Pose& world_from_cam,
                            const Intrinsics& camera,
                            double near_plane) {
  const Pose cam_from_world = world_from_cam.Inverse();
  const Eigen::Matrix3d rotation = cam_from_world.RotationMatrix();
  FrameCamera frame{};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) frame.rotation[3 * r + c] = static_cast<float>(rotation(r, c));
    frame.translation[r] = static_cast<float>(cam_from_world.translation[r]);
    frame.centre[r] = static_cast<float>(world_from_cam.translation[r]);
  }
  frame.fx = static_cast<float>(camera.fx);
  frame.fy = static_cast<float>(camera.fy);
  frame.cx = static_cast<float>(camera.cx);
  frame.cy = static_cast<float>(camera.cy);
  frame.limit_x = static_cast<float>(1.3 * camera.width / (2.0 * camera.fx));
  frame.limit_y = static_cast<float>(1.3 * camera.height / (2.0 * camera.fy));
  frame.near_plane = static_cast<float>(near_plane);
  frame.width = camera.width;
  frame.height = camera.height;
  return frame;
}

ProjectFn ProjectKernel(SimdLevel level) {
  switch (level) {
#if defined(__AVX512F__)
    case SimdLevel::kAvx512:
      return &Project<simd::Avx512Lanes>;
#endif
#if defined(__AVX2__) && defined(__FMA__)
    case SimdLevel::kAvx2:
      return &Project<simd::Avx2Lanes>;
#endif
    default:
      return &Project<simd::ScalarLanes>;
  }
}

}  // namespace posecompass::render_internal
