#include "posecompass/reconstruct/raster.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "posecompass/scene/sh_basis.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

constexpr int kTile = 16;
constexpr int kTilePixels = kTile * kTile;
constexpr double kMinAlpha = 1.0 / 255.0;
constexpr double kMaxAlpha = 0.99;
constexpr double kMinTransmittance = 1e-4;
constexpr double kLowPass = 0.3;

// The SH basis at unit direction d and, when `gradient` is non-null, its
// derivatives: gradient[3 k + a] = d basis_k / d d_a.
void ShBasis(int degree, const Eigen::Vector3d& d, double* basis, double* gradient) {
  const double x = d.x(), y = d.y(), z = d.z();
  const auto set = [&](int k, double value, double gx, double gy, double gz) {
    basis[k] = value;
    if (gradient != nullptr) {
      gradient[3 * k] = gx;
      gradient[3 * k + 1] = gy;
      gradient[3 * k + 2] = gz;
    }
  };
  set(0, sh::kC0, 0, 0, 0);
  if (degree < 1) return;
  set(1, -sh::kC1 * y, 0, -sh::kC1, 0);
  set(2, sh::kC1 * z, 0, 0, sh::kC1);
  set(3, -sh::kC1 * x, -sh::kC1, 0, 0);
  if (degree < 2) return;
  const double xx = x * x, yy = y * y, zz = z * z;
  set(4, sh::kC2[0] * x * y, sh::kC2[0] * y, sh::kC2[0] * x, 0);
  set(5, sh::kC2[1] * y * z, 0, sh::kC2[1] * z, sh::kC2[1] * y);
  set(6,
      sh::kC2[2] * (2 * zz - xx - yy),
      -2 * sh::kC2[2] * x,
      -2 * sh::kC2[2] * y,
      4 * sh::kC2[2] * z);
  set(7, sh::kC2[3] * x * z, sh::kC2[3] * z, 0, sh::kC2[3] * x);
  set(8, sh::kC2[4] * (xx - yy), 2 * sh::kC2[4] * x, -2 * sh::kC2[4] * y, 0);
  if (degree < 3) return;
  set(9, sh::kC3[0] * y * (3 * xx - yy), 6 * sh::kC3[0] * x * y, sh::kC3[0] * (3 * xx - 3 * yy), 0);
  set(10, sh::kC3[1] * x * y * z, sh::kC3[1] * y * z, sh::kC3[1] * x * z, sh::kC3[1] * x * y);
  set(11,
      sh::kC3[2] * y * (4 * zz - xx - yy),
      -2 * sh::kC3[2] * x * y,
      sh::kC3[2] * (4 * zz - xx - 3 * yy),
      8 * sh::kC3[2] * y * z);
  set(12,
      sh::kC3[3] * z * (2 * zz - 3 * xx - 3 * yy),
      -6 * sh::kC3[3] * x * z,
      -6 * sh::kC3[3] * y * z,
      sh::kC3[3] * (6 * zz - 3 * xx - 3 * yy));
  set(13,
      sh::kC3[4] * x * (4 * zz - xx - yy),
      sh::kC3[4] * (4 * zz - 3 * xx - yy),
      -2 * sh::kC3[4] * x * y,
      8 * sh::kC3[4] * x * z);
  set(14,
      sh::kC3[5] * z * (xx - yy),
      2 * sh::kC3[5] * x * z,
      -2 * sh::kC3[5] * y * z,
      sh::kC3[5] * (xx - yy));
  set(15,
      sh::kC3[6] * x * (xx - 3 * yy),
      sh::kC3[6] * (3 * xx - 3 * yy),
      -6 * sh::kC3[6] * x * y,
      0);
}

struct Camera {
  Eigen::Matrix3d rotation;  // cam_from_world
  Eigen::Vector3d translation;
  Eigen::Vector3d centre;  // in the scene frame
  double fx, fy, cx, cy;
  double limit_x, limit_y;
  double near_plane;
  int width, height;
};

// Every intermediate of one Gaussian's projection, in double.
struct Projection {
  double opacity;
  Eigen::Vector3d view;
  double quaternion_norm;         // 0: the rotation was taken as identity
  Eigen::Vector4d quaternion;     // unit, w x y z
  Eigen::Matrix3d rotation;       // R(q)
  Eigen::Vector3d scale;          // exp(log_scale)
  Eigen::Matrix3d rs;             // R S
  Eigen::Matrix3d sigma;          // R S^2 R^T
  bool clamped_x, clamped_y;      // x/z, y/z at the Jacobian's clamp
  double clamp_x, clamp_y;        // the clamped x/z, y/z
  Eigen::Matrix<double, 2, 3> t;  // J R_cw
  Eigen::Matrix2d cov;            // Sigma2d + 0.3 I
  Eigen::Matrix2d conic;          // its inverse
  double mean_x, mean_y;
  double radius;  // of the circle holding alpha >= 1/255
  Eigen::Vector3d direction_raw;
  double direction_norm;
  double basis[16];
  double color[3];
  bool color_clamped[3];
};

// Projects Gaussian i (everything but the colour); false when it is culled
// (opacity < 1/255, z <= near, det <= 0).
bool Project(const GaussianScene& scene, size_t i, const Camera& cam, Projection* out) {
  Projection& p = *out;
  p.opacity = 1.0 / (1.0 + std::exp(-double{scene.opacity_logits[i]}));
  if (!(p.opacity >= 1.0 / 255.0)) return false;
  const Eigen::Vector3d position(
      scene.positions[3 * i], scene.positions[3 * i + 1], scene.positions[3 * i + 2]);
  p.view = cam.rotation * position + cam.translation;
  if (p.view.z() <= cam.near_plane) return false;
  {
    // Off screen for sure: the centre lies farther outside the image than a
    // bound on the alpha circle's radius (lambda_max(Sigma2d) <= |J|_F^2
    // max scale^2 + 0.3), so the covariance and colour need not be formed.
    const double vz = p.view.z();
    const double u = std::clamp(p.view.x() / vz, -cam.limit_x, cam.limit_x);
    const double v = std::clamp(p.view.y() / vz, -cam.limit_y, cam.limit_y);
    const double max_log_scale = std::max({double{scene.log_scales[3 * i]},
                                           double{scene.log_scales[3 * i + 1]},
                                           double{scene.log_scales[3 * i + 2]}});
    const double s2 = std::exp(2.0 * max_log_scale);
    const double j2 = (cam.fx * cam.fx * (1 + u * u) + cam.fy * cam.fy * (1 + v * v)) / (vz * vz);
    const double bound =
        std::sqrt((2.0 * std::log(255.0 * p.opacity) + 0.01) * (j2 * s2 + kLowPass) * 1.01) + 1.0;
    const double mx = cam.fx * p.view.x() / vz + cam.cx, my = cam.fy * p.view.y() / vz + cam.cy;
    if (mx + bound < 0.0 || mx - bound > cam.width || my + bound < 0.0 || my - bound > cam.height) {
      return false;
    }
  }

  const Eigen::Vector4d q(scene.rotations[4 * i],
                          scene.rotations[4 * i + 1],
                          scene.rotations[4 * i + 2],
                          scene.rotations[4 * i + 3]);
  p.quaternion_norm = q.norm();
  p.quaternion =
      p.quaternion_norm > 0 ? Eigen::Vector4d(q / p.quaternion_norm) : Eigen::Vector4d(1, 0, 0, 0);
  const double w = p.quaternion[0], x = p.quaternion[1], y = p.quaternion[2], z = p.quaternion[3];
  p.rotation << 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
      2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x), 2 * (x * z - w * y),
      2 * (y * z + w * x), 1 - 2 * (x * x + y * y);
  for (int a = 0; a < 3; ++a) p.scale[a] = std::exp(double{scene.log_scales[3 * i + a]});
  p.rs = p.rotation * p.scale.asDiagonal();
  p.sigma = p.rs * p.rs.transpose();

  const double vz = p.view.z();
  const double u = p.view.x() / vz, v = p.view.y() / vz;
  p.clamped_x = u < -cam.limit_x || u > cam.limit_x;
  p.clamped_y = v < -cam.limit_y || v > cam.limit_y;
  p.clamp_x = std::clamp(u, -cam.limit_x, cam.limit_x);
  p.clamp_y = std::clamp(v, -cam.limit_y, cam.limit_y);
  Eigen::Matrix<double, 2, 3> jacobian;
  jacobian << cam.fx / vz, 0, -cam.fx * p.clamp_x / vz, 0, cam.fy / vz, -cam.fy * p.clamp_y / vz;
  p.t = jacobian * cam.rotation;
  p.cov = p.t * p.sigma * p.t.transpose();
  p.cov(0, 0) += kLowPass;
  p.cov(1, 1) += kLowPass;
  const double det = p.cov.determinant();
  if (!(det > 0)) return false;
  p.conic << p.cov(1, 1) / det, -p.cov(0, 1) / det, -p.cov(0, 1) / det, p.cov(0, 0) / det;
  p.mean_x = cam.fx * u + cam.cx;
  p.mean_y = cam.fy * v + cam.cy;
  const double mid = 0.5 * (p.cov(0, 0) + p.cov(1, 1));
  const double lambda_max = mid + std::sqrt(std::max(0.0, mid * mid - det));
  p.radius = std::sqrt((2.0 * std::log(255.0 * p.opacity) + 0.01) * lambda_max * 1.01);
  return true;
}

// The SH colour of a projected Gaussian (after Project returned true).
void ProjectColor(
    const GaussianScene& scene, size_t i, int degree, const Camera& cam, Projection* out) {
  Projection& p = *out;
  const Eigen::Vector3d position(
      scene.positions[3 * i], scene.positions[3 * i + 1], scene.positions[3 * i + 2]);
  p.direction_raw = position - cam.centre;
  p.direction_norm = p.direction_raw.norm();
  const Eigen::Vector3d direction = p.direction_norm > 0
                                        ? Eigen::Vector3d(p.direction_raw / p.direction_norm)
                                        : Eigen::Vector3d(0, 0, 1);
  ShBasis(degree, direction, p.basis, nullptr);
  const int k = scene.sh_coefficients();
  const int active = (degree + 1) * (degree + 1);
  const float* sh = &scene.sh[i * 3 * static_cast<size_t>(k)];
  for (int c = 0; c < 3; ++c) {
    double sum = 0.0;
    for (int j = 0; j < active; ++j) sum += p.basis[j] * sh[c * k + j];
    p.color_clamped[c] = sum + 0.5 < 0.0;
    p.color[c] = std::max(0.0, sum + 0.5);
  }
}

// What the blend reads of a Gaussian.
struct Splat {
  double mean_x, mean_y;
  double conic_a, conic_b, conic_c;  // Sigma2d^-1 = [a b; b c]
  double opacity;
  // Below this power alpha < 1/255 for sure (ln(1/(255 opacity)) less a
  // margin): the exponential is skipped there.
  double min_power;
  double color[3];
  double depth;
  std::int32_t x0, x1, y0, y1;  // inclusive pixel box of the alpha >= 1/255 circle
};

// The per-(Gaussian, pixel-set) 2D gradients a tile writes, and their layout.
enum Grad2d {
  kGMeanX,
  kGMeanY,
  kGConicA,
  kGConicB,
  kGConicC,
  kGOpacity,
  kGRed,
  kGGreen,
  kGBlue,
  kGDepth,
  kGrad2d
};

// The blend of one (Gaussian, pixel) pair, shared by forward and backward so
// both make the same decisions with the same arithmetic.
struct Sample {
  double dx, dy, power, gauss, alpha;
  bool clamped;
};
inline bool Evaluate(const Splat& g, int x, int y, Sample* s) {
  s->dx = g.mean_x - (x + 0.5);
  s->dy = g.mean_y - (y + 0.5);
  s->power =
      -0.5 * (g.conic_a * s->dx * s->dx + g.conic_c * s->dy * s->dy) - g.conic_b * s->dx * s->dy;
  if (s->power > 0.0 || s->power < g.min_power) return false;
  s->gauss = std::exp(s->power);
  const double raw = g.opacity * s->gauss;
  s->clamped = raw > kMaxAlpha;
  s->alpha = s->clamped ? kMaxAlpha : raw;
  return s->alpha >= kMinAlpha;
}

// The pixels of row y, within [x_lo, x_hi], that can reach alpha 1/255: the
// chord of the ellipse power >= min_power (widened by 1e-3 px; every pixel
// in it still goes through Evaluate's exact tests). False when empty.
inline bool RowSpan(const Splat& g, int y, int x_lo, int x_hi, int* x0, int* x1) {
  const double dy = g.mean_y - (y + 0.5);
  const double r2 = -2.0 * g.min_power;
  const double half_b = g.conic_b * dy;
  const double disc = half_b * half_b - g.conic_a * (g.conic_c * dy * dy - r2);
  if (disc < 0.0) return false;
  const double root = std::sqrt(disc);
  // dx = mean_x - (x + 0.5) in [(-half_b - root) / a, (-half_b + root) / a].
  const double dx_lo = (-half_b - root) / g.conic_a, dx_hi = (-half_b + root) / g.conic_a;
  *x0 = std::max(x_lo, static_cast<int>(std::ceil(g.mean_x - dx_hi - 0.5 - 1e-3)));
  *x1 = std::min(x_hi, static_cast<int>(std::floor(g.mean_x - dx_lo - 0.5 + 1e-3)));
  return *x0 <= *x1;
}

// LSD radix sort of (key, value) pairs by key, stable.
void RadixSort(std::vector<std::uint32_t>* keys,
               std::vector<std::uint32_t>* values,
               std::vector<std::uint32_t>* key_scratch,
               std::vector<std::uint32_t>* value_scratch) {
  const size_t n = keys->size();
  key_scratch->resize(n);
  value_scratch->resize(n);
  for (int shift = 0; shift < 32; shift += 8) {
    size_t count[257] = {};
    for (size_t i = 0; i < n; ++i) ++count[(((*keys)[i] >> shift) & 0xFF) + 1];
    for (int b = 0; b < 256; ++b) count[b + 1] += count[b];
    for (size_t i = 0; i < n; ++i) {
      const size_t slot = count[((*keys)[i] >> shift) & 0xFF]++;
      (*key_scratch)[slot] = (*keys)[i];
      (*value_scratch)[slot] = (*values)[i];
    }
    keys->swap(*key_scratch);
    values->swap(*value_scratch);
  }
}

template <class Body>
void ParallelFor(size_t n, size_t grain, const Body& body) {
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, grain),
                    [&](const tbb::blocked_range<size_t>& r) {
                      for (size_t i = r.begin(); i != r.end(); ++i) body(i);
                    });
}

}  // namespace

void SceneGradients::Reset(const GaussianScene& scene) {
  const size_t n = scene.size();
  positions.assign(3 * n, 0.0f);
  log_scales.assign(3 * n, 0.0f);
  rotations.assign(4 * n, 0.0f);
  opacity_logits.assign(n, 0.0f);
  sh.assign(3 * static_cast<size_t>(scene.sh_coefficients()) * n, 0.0f);
  mean2d.assign(2 * n, 0.0f);
}

struct DifferentiableRasterizer::Impl {
  RasterOptions options;
  tbb::task_arena arena;

  // The last Forward.
  const GaussianScene* scene = nullptr;
  int degree = 0;
  Camera cam{};
  int tiles_x = 0, tiles_y = 0;
  std::vector<Splat> splats;          // [N]
  std::vector<std::uint8_t> visible;  // [N]
  std::vector<float> radii;           // [N] pixels, 0 if not visible
  // [N] tiles each visible Gaussian touches: a compact copy of the boxes, so
  // that binning in depth order reads 8 bytes a Gaussian, not a whole Splat.
  struct TileRange {
    std::uint16_t x0, x1, y0, y1;
  };
  std::vector<TileRange> ranges;
  std::vector<std::uint32_t> order;      // visible Gaussians (indices) front to back
  std::vector<size_t> tile_offsets;      // [tiles + 1]
  std::vector<Splat> sorted;             // the visible ones, front to back
  std::vector<std::uint32_t> tile_list;  // positions in `sorted`, tile-major, front to back
  std::vector<double> final_t;           // [pixels]
  std::vector<double> depth_sum;         // [pixels] D
  std::vector<std::uint32_t> last;       // [pixels] 1 + position in the tile list of the last blend
  RasterStats stats;

  // Scratch.
  std::vector<std::uint32_t> keys, key_scratch, value_scratch;
  std::vector<size_t> cursor;
  std::vector<double> entry_grads;   // [entries, kGrad2d]
  std::vector<double> grads2d;       // [visible, kGrad2d] by position in `sorted`
  std::vector<size_t> chunk_counts;  // [chunks, tiles] binning scratch

  explicit Impl(const RasterOptions& o)
      : options(o), arena(o.threads > 0 ? o.threads : tbb::task_arena::automatic) {}

  void ForwardTile(int tile, RasterImages* out, std::uint64_t* blends);
  void BackwardTile(int tile, const float* d_rgb, const float* d_alpha, const float* d_depth);
  // The scene gradients of the Gaussian at `position` in depth order.
  void BackwardGaussian(size_t position, SceneGradients* g) const;
};

DifferentiableRasterizer::DifferentiableRasterizer(const RasterOptions& options)
    : impl_(std::make_unique<Impl>(options)) {}
DifferentiableRasterizer::~DifferentiableRasterizer() = default;

const RasterOptions& DifferentiableRasterizer::options() const { return impl_->options; }
const std::vector<std::uint8_t>& DifferentiableRasterizer::visible() const {
  return impl_->visible;
}
const std::vector<float>& DifferentiableRasterizer::radii() const { return impl_->radii; }
const RasterStats& DifferentiableRasterizer::stats() const { return impl_->stats; }

void DifferentiableRasterizer::Forward(const GaussianScene& scene,
                                       int active_sh_degree,
                                       const Pose& world_from_cam,
                                       const Intrinsics& camera,
                                       RasterImages* out) {
  Impl& s = *impl_;
  const size_t n = scene.size();
  const size_t k = static_cast<size_t>(scene.sh_coefficients());
  if (scene.sh_degree < 0 || scene.sh_degree > 3 || scene.positions.size() != 3 * n ||
      scene.log_scales.size() != 3 * n || scene.rotations.size() != 4 * n ||
      scene.sh.size() != 3 * k * n) {
    throw InputError("rasterizer: the scene's arrays do not match its " + std::to_string(n) +
                     " Gaussians and SH degree " + std::to_string(scene.sh_degree));
  }
  if (active_sh_degree < 0 || active_sh_degree > scene.sh_degree) {
    throw InputError("rasterizer: active SH degree " + std::to_string(active_sh_degree) +
                     " outside 0.." + std::to_string(scene.sh_degree));
  }
  camera.Check("rasterizer camera");
  s.scene = &scene;
  s.degree = active_sh_degree;
  const Pose cam_from_world = world_from_cam.Inverse();
  s.cam.rotation = cam_from_world.RotationMatrix();
  s.cam.translation = cam_from_world.translation;
  s.cam.centre = world_from_cam.translation;
  s.cam.fx = camera.fx;
  s.cam.fy = camera.fy;
  s.cam.cx = camera.cx;
  s.cam.cy = camera.cy;
  s.cam.limit_x = 1.3 * camera.width / (2.0 * camera.fx);
  s.cam.limit_y = 1.3 * camera.height / (2.0 * camera.fy);
  s.cam.near_plane = s.options.near_plane;
  s.cam.width = camera.width;
  s.cam.height = camera.height;
  s.tiles_x = (camera.width + kTile - 1) / kTile;
  s.tiles_y = (camera.height + kTile - 1) / kTile;
  const int tiles = s.tiles_x * s.tiles_y;

  s.splats.resize(n);
  s.visible.assign(n, 0);
  s.radii.assign(n, 0.0f);
  s.ranges.resize(n);
  s.arena.execute([&] {
    ParallelFor(n, 256, [&](size_t i) {
      Projection p;
      if (!Project(scene, i, s.cam, &p)) return;
      Splat& g = s.splats[i];
      g.x0 = std::max(0, static_cast<int>(std::ceil(p.mean_x - p.radius - 0.5)));
      g.x1 = std::min(camera.width - 1, static_cast<int>(std::floor(p.mean_x + p.radius - 0.5)));
      g.y0 = std::max(0, static_cast<int>(std::ceil(p.mean_y - p.radius - 0.5)));
      g.y1 = std::min(camera.height - 1, static_cast<int>(std::floor(p.mean_y + p.radius - 0.5)));
      if (g.x0 > g.x1 || g.y0 > g.y1) return;
      ProjectColor(scene, i, active_sh_degree, s.cam, &p);
      g.mean_x = p.mean_x;
      g.mean_y = p.mean_y;
      g.conic_a = p.conic(0, 0);
      g.conic_b = p.conic(0, 1);
      g.conic_c = p.conic(1, 1);
      g.opacity = p.opacity;
      g.min_power = std::log(1.0 / (255.0 * p.opacity)) - 1e-9;
      for (int c = 0; c < 3; ++c) g.color[c] = p.color[c];
      g.depth = p.view.z();
      s.visible[i] = 1;
      s.radii[i] = static_cast<float>(p.radius);
      s.ranges[i] = {static_cast<std::uint16_t>(g.x0 / kTile),
                     static_cast<std::uint16_t>(g.x1 / kTile),
                     static_cast<std::uint16_t>(g.y0 / kTile),
                     static_cast<std::uint16_t>(g.y1 / kTile)};
    });
  });

  // Front to back: the depth's float bits order positive depths; the stable
  // sort keeps index order for ties.
  s.keys.clear();
  s.order.clear();
  for (size_t i = 0; i < n; ++i) {
    if (!s.visible[i]) continue;
    const float depth = static_cast<float>(s.splats[i].depth);
    std::uint32_t bits;
    std::memcpy(&bits, &depth, sizeof(bits));
    s.keys.push_back(bits);
    s.order.push_back(static_cast<std::uint32_t>(i));
  }
  RadixSort(&s.keys, &s.order, &s.key_scratch, &s.value_scratch);
  // The visible splats in depth order: a tile walks its list through
  // ascending addresses.
  const size_t visible = s.order.size();
  s.sorted.resize(visible);
  s.arena.execute(
      [&] { ParallelFor(visible, 1024, [&](size_t j) { s.sorted[j] = s.splats[s.order[j]]; }); });

  // Binning in fixed chunks of depth order: each chunk counts its entries
  // per tile, the counts' prefix sums (tile-major, then chunk) give every
  // chunk its own cursors, and the list is the one a serial pass writes.
  const size_t chunk = 4096;
  const size_t chunks = (visible + chunk - 1) / chunk;
  const size_t tile_count = static_cast<size_t>(tiles);
  s.chunk_counts.assign(chunks * tile_count, 0);
  const auto for_each_tile = [&](size_t j, const auto& body) {
    const Impl::TileRange r = s.ranges[s.order[j]];
    for (int ty = r.y0; ty <= r.y1; ++ty) {
      for (int tx = r.x0; tx <= r.x1; ++tx) body(static_cast<size_t>(ty * s.tiles_x + tx));
    }
  };
  s.arena.execute([&] {
    ParallelFor(chunks, 1, [&](size_t c) {
      size_t* counts = &s.chunk_counts[c * tile_count];
      for (size_t j = c * chunk; j < std::min(visible, (c + 1) * chunk); ++j) {
        for_each_tile(j, [&](size_t t) { ++counts[t]; });
      }
    });
  });
  s.tile_offsets.assign(tile_count + 1, 0);
  size_t total = 0;
  for (size_t t = 0; t < tile_count; ++t) {
    s.tile_offsets[t] = total;
    for (size_t c = 0; c < chunks; ++c) {
      const size_t count = s.chunk_counts[c * tile_count + t];
      s.chunk_counts[c * tile_count + t] = total;  // now the chunk's cursor in tile t
      total += count;
    }
  }
  s.tile_offsets[tile_count] = total;
  s.tile_list.resize(total);
  s.arena.execute([&] {
    ParallelFor(chunks, 1, [&](size_t c) {
      size_t* cursor = &s.chunk_counts[c * tile_count];
      for (size_t j = c * chunk; j < std::min(visible, (c + 1) * chunk); ++j) {
        for_each_tile(j,
                      [&](size_t t) { s.tile_list[cursor[t]++] = static_cast<std::uint32_t>(j); });
      }
    });
  });

  const size_t pixels = static_cast<size_t>(camera.width) * camera.height;
  out->rgb = Image(camera.width, camera.height, 3);
  out->alpha = Image(camera.width, camera.height, 1);
  out->depth = Image(camera.width, camera.height, 1);
  s.final_t.assign(pixels, 1.0);
  s.depth_sum.assign(pixels, 0.0);
  s.last.assign(pixels, 0);
  std::vector<std::uint64_t> blends(static_cast<size_t>(tiles), 0);
  s.arena.execute([&] {
    ParallelFor(static_cast<size_t>(tiles), 1, [&](size_t t) {
      s.ForwardTile(static_cast<int>(t), out, &blends[t]);
    });
  });
  s.stats.visible = s.order.size();
  s.stats.tile_entries = s.tile_list.size();
  s.stats.blends = 0;
  for (const std::uint64_t b : blends) s.stats.blends += b;
}

void DifferentiableRasterizer::Impl::ForwardTile(int tile,
                                                 RasterImages* out,
                                                 std::uint64_t* blends) {
  const int width = cam.width;
  const int x_begin = (tile % tiles_x) * kTile, y_begin = (tile / tiles_x) * kTile;
  const int x_end = std::min(width, x_begin + kTile), y_end = std::min(cam.height, y_begin + kTile);
  double t_state[kTilePixels], r_state[kTilePixels], g_state[kTilePixels], b_state[kTilePixels],
      d_state[kTilePixels];
  std::uint32_t last_state[kTilePixels];
  bool done[kTilePixels];
  for (int p = 0; p < kTilePixels; ++p) {
    t_state[p] = 1.0;
    r_state[p] = g_state[p] = b_state[p] = d_state[p] = 0.0;
    last_state[p] = 0;
    done[p] = false;
  }
  int active = (x_end - x_begin) * (y_end - y_begin);
  std::uint64_t count = 0;
  const size_t begin = tile_offsets[tile], end = tile_offsets[tile + 1];
  for (size_t e = begin; e < end && active > 0; ++e) {
    const Splat& g = sorted[tile_list[e]];
    const int gx0 = std::max(g.x0, x_begin), gx1 = std::min(g.x1, x_end - 1);
    const int gy0 = std::max(g.y0, y_begin), gy1 = std::min(g.y1, y_end - 1);
    for (int y = gy0; y <= gy1; ++y) {
      int x0, x1;
      if (!RowSpan(g, y, gx0, gx1, &x0, &x1)) continue;
      for (int x = x0; x <= x1; ++x) {
        const int p = (y - y_begin) * kTile + (x - x_begin);
        if (done[p]) continue;
        Sample sample;
        if (!Evaluate(g, x, y, &sample)) continue;
        const double next_t = t_state[p] * (1.0 - sample.alpha);
        if (next_t < kMinTransmittance) {
          done[p] = true;
          --active;
          continue;
        }
        const double weight = sample.alpha * t_state[p];
        r_state[p] += g.color[0] * weight;
        g_state[p] += g.color[1] * weight;
        b_state[p] += g.color[2] * weight;
        d_state[p] += g.depth * weight;
        t_state[p] = next_t;
        last_state[p] = static_cast<std::uint32_t>(e - begin + 1);
        ++count;
      }
    }
  }
  for (int y = y_begin; y < y_end; ++y) {
    for (int x = x_begin; x < x_end; ++x) {
      const int p = (y - y_begin) * kTile + (x - x_begin);
      const size_t i = static_cast<size_t>(y) * width + x;
      const double t = t_state[p];
      out->rgb.data[3 * i] = static_cast<float>(r_state[p] + t * options.background[0]);
      out->rgb.data[3 * i + 1] = static_cast<float>(g_state[p] + t * options.background[1]);
      out->rgb.data[3 * i + 2] = static_cast<float>(b_state[p] + t * options.background[2]);
      out->alpha.data[i] = static_cast<float>(1.0 - t);
      out->depth.data[i] = static_cast<float>(d_state[p] / std::max(1.0 - t, 1e-10));
      final_t[i] = t;
      depth_sum[i] = d_state[p];
      last[i] = last_state[p];
    }
  }
  *blends = count;
}

void DifferentiableRasterizer::Backward(const float* d_rgb,
                                        const float* d_alpha,
                                        const float* d_depth,
                                        SceneGradients* gradients) {
  Impl& s = *impl_;
  if (s.scene == nullptr) throw InputError("rasterizer: Backward before Forward");
  if (d_rgb == nullptr) throw InputError("rasterizer: Backward needs the colour gradient");
  const GaussianScene& scene = *s.scene;
  const int tiles = s.tiles_x * s.tiles_y;
  s.entry_grads.resize(s.tile_list.size() * kGrad2d);  // every entry is written by its tile
  s.arena.execute([&] {
    ParallelFor(static_cast<size_t>(tiles), 1, [&](size_t t) {
      s.BackwardTile(static_cast<int>(t), d_rgb, d_alpha, d_depth);
    });
  });
  // Per Gaussian, in tile order: the same sums for any thread count. A
  // tile's list ascends in depth position, so a range of positions is one
  // run of every tile's list.
  const size_t visible = s.order.size();
  s.grads2d.resize(visible * kGrad2d);
  gradients->Reset(scene);
  s.arena.execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, visible, 2048), [&](const tbb::blocked_range<size_t>& range) {
          const size_t j0 = range.begin(), j1 = range.end();
          std::fill(s.grads2d.begin() + static_cast<std::ptrdiff_t>(j0 * kGrad2d),
                    s.grads2d.begin() + static_cast<std::ptrdiff_t>(j1 * kGrad2d),
                    0.0);
          for (int t = 0; t < tiles; ++t) {
            const auto first = s.tile_list.begin() + static_cast<std::ptrdiff_t>(s.tile_offsets[t]);
            const auto last =
                s.tile_list.begin() + static_cast<std::ptrdiff_t>(s.tile_offsets[t + 1]);
            for (auto it = std::lower_bound(first, last, static_cast<std::uint32_t>(j0));
                 it != last && *it < j1;
                 ++it) {
              double* target = &s.grads2d[*it * static_cast<size_t>(kGrad2d)];
              const double* source =
                  &s.entry_grads[static_cast<size_t>(it - s.tile_list.begin()) * kGrad2d];
              for (int f = 0; f < kGrad2d; ++f) target[f] += source[f];
            }
          }
          for (size_t j = j0; j < j1; ++j) s.BackwardGaussian(j, gradients);
        });
  });
}

void DifferentiableRasterizer::Impl::BackwardTile(int tile,
                                                  const float* d_rgb,
                                                  const float* d_alpha,
                                                  const float* d_depth) {
  const int width = cam.width;
  const int x_begin = (tile % tiles_x) * kTile, y_begin = (tile / tiles_x) * kTile;
  const int x_end = std::min(width, x_begin + kTile), y_end = std::min(cam.height, y_begin + kTile);
  // Per pixel: the transmittance after the Gaussians still to visit, the
  // colour and depth they leave behind them (S), and dLoss/d(C, D, T_final).
  double t_state[kTilePixels], t_final[kTilePixels], suffix[kTilePixels][4], grad[kTilePixels][4],
      grad_t[kTilePixels];
  std::uint32_t last_state[kTilePixels];
  std::uint32_t max_last = 0;
  for (int p = 0; p < kTilePixels; ++p) last_state[p] = 0;
  for (int y = y_begin; y < y_end; ++y) {
    for (int x = x_begin; x < x_end; ++x) {
      const int p = (y - y_begin) * kTile + (x - x_begin);
      const size_t i = static_cast<size_t>(y) * width + x;
      const double t = final_t[i];
      t_state[p] = t_final[p] = t;
      for (int c = 0; c < 4; ++c) suffix[p][c] = 0.0;
      double g_t = 0.0;
      for (int c = 0; c < 3; ++c) {
        grad[p][c] = d_rgb[3 * i + c];
        g_t += d_rgb[3 * i + c] * double{options.background[c]};
      }
      // alpha and depth as the forward wrote them: A = 1 - T, D / max(A, 1e-10).
      const double a = 1.0 - final_t[i];
      grad[p][3] = 0.0;
      if (d_alpha != nullptr) g_t -= d_alpha[i];
      if (d_depth != nullptr) {
        grad[p][3] = d_depth[i] / std::max(a, 1e-10);
        if (a > 1e-10) g_t += d_depth[i] * depth_sum[i] / (a * a);
      }
      grad_t[p] = g_t;
      last_state[p] = last[i];
      max_last = std::max(max_last, last[i]);
    }
  }
  const size_t begin = tile_offsets[tile];
  // Entries behind every pixel's last blend get nothing.
  std::fill(entry_grads.begin() + static_cast<std::ptrdiff_t>((begin + max_last) * kGrad2d),
            entry_grads.begin() + static_cast<std::ptrdiff_t>(tile_offsets[tile + 1] * kGrad2d),
            0.0);
  for (std::uint32_t k = max_last; k-- > 0;) {
    const size_t e = begin + k;
    const Splat& g = sorted[tile_list[e]];
    const int gx0 = std::max(g.x0, x_begin), gx1 = std::min(g.x1, x_end - 1);
    const int gy0 = std::max(g.y0, y_begin), gy1 = std::min(g.y1, y_end - 1);
    const double color[4] = {g.color[0], g.color[1], g.color[2], g.depth};
    double acc[kGrad2d] = {};
    for (int y = gy0; y <= gy1; ++y) {
      int x0, x1;
      if (!RowSpan(g, y, gx0, gx1, &x0, &x1)) continue;
      for (int x = x0; x <= x1; ++x) {
        const int p = (y - y_begin) * kTile + (x - x_begin);
        if (k >= last_state[p]) continue;
        Sample sample;
        if (!Evaluate(g, x, y, &sample)) continue;
        const double alpha = sample.alpha;
        const double t_before = t_state[p] / (1.0 - alpha);
        const double weight = alpha * t_before;
        double d_alpha_total = -grad_t[p] * t_final[p] / (1.0 - alpha);
        for (int c = 0; c < 4; ++c) {
          acc[kGRed + c] += grad[p][c] * weight;
          d_alpha_total += t_before * grad[p][c] * (color[c] - suffix[p][c]);
          suffix[p][c] = alpha * color[c] + (1.0 - alpha) * suffix[p][c];
        }
        t_state[p] = t_before;
        if (sample.clamped) continue;
        acc[kGOpacity] += d_alpha_total * sample.gauss;
        const double d_power = d_alpha_total * alpha;
        const double dx = sample.dx, dy = sample.dy;
        acc[kGMeanX] -= d_power * (g.conic_a * dx + g.conic_b * dy);
        acc[kGMeanY] -= d_power * (g.conic_b * dx + g.conic_c * dy);
        acc[kGConicA] -= 0.5 * d_power * dx * dx;
        acc[kGConicB] -= d_power * dx * dy;
        acc[kGConicC] -= 0.5 * d_power * dy * dy;
      }
    }
    std::memcpy(&entry_grads[e * kGrad2d], acc, sizeof(acc));
  }
}

void DifferentiableRasterizer::Impl::BackwardGaussian(size_t position, SceneGradients* out) const {
  const size_t i = order[position];
  const double* g2 = &grads2d[position * kGrad2d];
  // A Gaussian no pixel's gradient reached (hidden behind saturated pixels,
  // or only in pixels with zero gradient) keeps the zeros Reset wrote: every
  // gradient below is linear in g2.
  bool reached = false;
  for (int f = 0; f < kGrad2d; ++f) reached = reached || g2[f] != 0.0;
  if (!reached) return;
  const GaussianScene& sc = *scene;
  Projection p;
  Project(sc, i, cam, &p);
  ProjectColor(sc, i, degree, cam, &p);
  out->mean2d[2 * i] = static_cast<float>(g2[kGMeanX]);
  out->mean2d[2 * i + 1] = static_cast<float>(g2[kGMeanY]);

  // Conic -> Sigma2d: d(Q) = -Q d(cov) Q.
  Eigen::Matrix2d g_conic;
  g_conic << g2[kGConicA], 0.5 * g2[kGConicB], 0.5 * g2[kGConicB], g2[kGConicC];
  const Eigen::Matrix2d g_cov = -p.conic * g_conic * p.conic;
  // cov = T Sigma T^T + 0.3 I.
  const Eigen::Matrix3d g_sigma = p.t.transpose() * g_cov * p.t;
  const Eigen::Matrix<double, 2, 3> g_t = 2.0 * g_cov * p.t * p.sigma;
  const Eigen::Matrix<double, 2, 3> g_j = g_t * cam.rotation.transpose();

  const double x = p.view.x(), y = p.view.y(), z = p.view.z();
  const double z2 = z * z, z3 = z2 * z;
  Eigen::Vector3d g_view(0, 0, 0);
  // Mean: fx x/z + cx, fy y/z + cy.
  g_view.x() += g2[kGMeanX] * cam.fx / z;
  g_view.y() += g2[kGMeanY] * cam.fy / z;
  g_view.z() -= g2[kGMeanX] * cam.fx * x / z2 + g2[kGMeanY] * cam.fy * y / z2;
  g_view.z() += g2[kGDepth];
  // Jacobian: fx/z, fy/z, -fx clamp(x/z)/z, -fy clamp(y/z)/z.
  g_view.z() -= g_j(0, 0) * cam.fx / z2 + g_j(1, 1) * cam.fy / z2;
  if (p.clamped_x) {
    g_view.z() += g_j(0, 2) * cam.fx * p.clamp_x / z2;
  } else {
    g_view.x() -= g_j(0, 2) * cam.fx / z2;
    g_view.z() += g_j(0, 2) * 2.0 * cam.fx * x / z3;
  }
  if (p.clamped_y) {
    g_view.z() += g_j(1, 2) * cam.fy * p.clamp_y / z2;
  } else {
    g_view.y() -= g_j(1, 2) * cam.fy / z2;
    g_view.z() += g_j(1, 2) * 2.0 * cam.fy * y / z3;
  }
  Eigen::Vector3d g_position = cam.rotation.transpose() * g_view;

  // Colour: SH coefficients and, through the view direction, the position.
  const int k = sc.sh_coefficients();
  const int active = (degree + 1) * (degree + 1);
  const float* sh = &sc.sh[i * 3 * static_cast<size_t>(k)];
  float* g_sh = &out->sh[i * 3 * static_cast<size_t>(k)];
  if (p.direction_norm > 0) {
    const Eigen::Vector3d direction = p.direction_raw / p.direction_norm;
    double basis[16], basis_grad[48];
    ShBasis(degree, direction, basis, basis_grad);
    Eigen::Vector3d g_direction(0, 0, 0);
    for (int c = 0; c < 3; ++c) {
      if (p.color_clamped[c]) continue;
      const double g_color = g2[kGRed + c];
      for (int j = 0; j < active; ++j) {
        g_sh[c * k + j] = static_cast<float>(g_color * basis[j]);
        for (int a = 0; a < 3; ++a)
          g_direction[a] += g_color * sh[c * k + j] * basis_grad[3 * j + a];
      }
    }
    g_position += (g_direction - direction * direction.dot(g_direction)) / p.direction_norm;
  }
  for (int a = 0; a < 3; ++a) out->positions[3 * i + a] = static_cast<float>(g_position[a]);

  // Sigma = M M^T, M = R S.
  const Eigen::Matrix3d g_m = 2.0 * g_sigma * p.rs;
  for (int a = 0; a < 3; ++a) {
    const double g_scale = g_m.col(a).dot(p.rotation.col(a));
    out->log_scales[3 * i + a] = static_cast<float>(g_scale * p.scale[a]);
  }
  Eigen::Matrix3d g_r = g_m * p.scale.asDiagonal();
  if (p.quaternion_norm > 0) {
    const double w = p.quaternion[0], qx = p.quaternion[1], qy = p.quaternion[2],
                 qz = p.quaternion[3];
    Eigen::Vector4d g_q;
    g_q[0] = 2 * (-qz * g_r(0, 1) + qy * g_r(0, 2) + qz * g_r(1, 0) - qx * g_r(1, 2) -
                  qy * g_r(2, 0) + qx * g_r(2, 1));
    g_q[1] = 2 * (qy * g_r(0, 1) + qz * g_r(0, 2) + qy * g_r(1, 0) - 2 * qx * g_r(1, 1) -
                  w * g_r(1, 2) + qz * g_r(2, 0) + w * g_r(2, 1) - 2 * qx * g_r(2, 2));
    g_q[2] = 2 * (-2 * qy * g_r(0, 0) + qx * g_r(0, 1) + w * g_r(0, 2) + qx * g_r(1, 0) +
                  qz * g_r(1, 2) - w * g_r(2, 0) + qz * g_r(2, 1) - 2 * qy * g_r(2, 2));
    g_q[3] = 2 * (-2 * qz * g_r(0, 0) - w * g_r(0, 1) + qx * g_r(0, 2) + w * g_r(1, 0) -
                  2 * qz * g_r(1, 1) + qy * g_r(1, 2) + qx * g_r(2, 0) + qy * g_r(2, 1));
    const Eigen::Vector4d g_raw = (g_q - p.quaternion * p.quaternion.dot(g_q)) / p.quaternion_norm;
    for (int a = 0; a < 4; ++a) out->rotations[4 * i + a] = static_cast<float>(g_raw[a]);
  }
  out->opacity_logits[i] = static_cast<float>(g2[kGOpacity] * p.opacity * (1.0 - p.opacity));
}

}  // namespace posecompass
