#include "posecompass/reconstruct/trainer.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <nanoflann.hpp>
#include <numeric>

#include "posecompass/image/ssim_loss.h"
#include "posecompass/reconstruct/raster.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/progress.h"
#include "posecompass/util/random.h"
#include "posecompass/util/stopwatch.h"

namespace posecompass {
namespace {

constexpr double kShC0 = 0.28209479177387814;
constexpr double kAdamBeta1 = 0.9;
constexpr double kAdamBeta2 = 0.999;
constexpr double kAdamEpsilon = 1e-15;
// Streams of the counter-based random numbers.
constexpr std::uint64_t kViewStream = 1;
constexpr std::uint64_t kSplitStream = 2;
constexpr std::uint64_t kInitStream = 3;

double Logit(double p) { return std::log(p / (1.0 - p)); }
double Sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

// A standard normal draw (Box-Muller on two uniforms).
double NextNormal(CounterRng& rng) {
  const double u1 = 1.0 - rng.NextUniform();  // (0, 1]
  const double u2 = rng.NextUniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * 3.14159265358979323846 * u2);
}

// The parameter arrays of a scene in a fixed order, with their floats per Gaussian.
struct ParameterArrays {
  std::vector<float>* arrays[5];
  size_t widths[5];
};
ParameterArrays Arrays(GaussianScene* s) {
  const size_t sh = 3 * static_cast<size_t>(s->sh_coefficients());
  return {{&s->positions, &s->log_scales, &s->rotations, &s->opacity_logits, &s->sh},
          {3, 3, 4, 1, sh}};
}

// kd-tree adaptor over [N, 3] float positions.
struct PointCloud {
  const std::vector<float>* positions;
  size_t kdtree_get_point_count() const { return positions->size() / 3; }
  float kdtree_get_pt(size_t i, size_t dim) const { return (*positions)[3 * i + dim]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

}  // namespace

void ReconstructOptions::Check() const {
  PC_CHECK_INPUT(iterations >= 1, "--iterations must be at least 1 (got {})", iterations);
  PC_CHECK_INPUT(max_gaussians >= 1, "--max-gaussians must be at least 1 (got {})", max_gaussians);
  PC_CHECK_INPUT(sh_degree >= 0 && sh_degree <= 3, "--sh-degree must be 0..3 (got {})", sh_degree);
  PC_CHECK_INPUT(lambda_dssim >= 0 && lambda_dssim <= 1,
                 "--lambda-dssim must be in [0, 1] (got {})",
                 lambda_dssim);
  PC_CHECK_INPUT(threads >= 0, "--threads must be >= 0 (got {})", threads);
}

double ReconstructOptions::ScheduleScale() const { return iterations / 30000.0; }

std::string SerializeOptions(const ReconstructOptions& options) {
  // The binding names every field in declaration order: a field added to
  // ReconstructOptions fails to compile here until it is written too.
  const auto& [iterations,
               max_gaussians,
               sh_degree,
               lambda_dssim,
               position_lr_init,
               position_lr_final,
               sh_dc_lr,
               opacity_lr,
               scale_lr,
               rotation_lr,
               densify_gradient_threshold,
               percent_dense,
               min_opacity,
               max_screen_radius,
               max_world_scale,
               visible_adam,
               background,
               threads,
               seed] = options;
  return fmt::format(
      "iterations={} max_gaussians={} sh_degree={} lambda_dssim={} position_lr_init={} "
      "position_lr_final={} sh_dc_lr={} opacity_lr={} scale_lr={} rotation_lr={} "
      "densify_gradient_threshold={} percent_dense={} min_opacity={} max_screen_radius={} "
      "max_world_scale={} visible_adam={} background={},{},{} threads={} seed={}",
      iterations,
      max_gaussians,
      sh_degree,
      lambda_dssim,
      position_lr_init,
      position_lr_final,
      sh_dc_lr,
      opacity_lr,
      scale_lr,
      rotation_lr,
      densify_gradient_threshold,
      percent_dense,
      min_opacity,
      max_screen_radius,
      max_world_scale,
      visible_adam,
      background[0],
      background[1],
      background[2],
      threads,
      seed);
}

ReconstructSchedule ReconstructSchedule::For(const ReconstructOptions& options) {
  const double s = options.ScheduleScale();
  const auto scaled = [s](int at_30k) {
    return std::max(1, static_cast<int>(std::lround(at_30k * s)));
  };
  ReconstructSchedule schedule;
  schedule.sh_interval = scaled(1000);
  schedule.densify_from = scaled(500);
  schedule.densify_until = scaled(15000);
  schedule.densify_interval = scaled(100);
  schedule.opacity_reset_interval = scaled(3000);
  return schedule;
}

double SceneExtent(const std::vector<Pose>& poses) {
  if (poses.empty()) return 1.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Pose& p : poses) mean += p.translation;
  mean /= static_cast<double>(poses.size());
  double largest = 0.0;
  for (const Pose& p : poses) largest = std::max(largest, (p.translation - mean).norm());
  // A single view (or views at one point) still needs a scale.
  return 1.1 * (largest > 0 ? largest : 1.0);
}

InitialPoints RandomPointsInFrusta(const TrainingViews& views,
                                   int count,
                                   double near_depth,
                                   double far_depth,
                                   std::uint64_t seed) {
  PC_CHECK_INPUT(!views.poses.empty(), "random initialisation needs at least one training view");
  PC_CHECK_INPUT(near_depth > 0 && far_depth > near_depth,
                 "--random-near / --random-far must satisfy 0 < near < far (got {} and {})",
                 near_depth,
                 far_depth);
  InitialPoints points;
  const double near3 = near_depth * near_depth * near_depth;
  const double far3 = far_depth * far_depth * far_depth;
  const Intrinsics& cam = views.camera;
  for (int i = 0; i < count; ++i) {
    CounterRng rng(seed, kInitStream, static_cast<std::uint64_t>(i));
    const Pose& pose = views.poses[rng.NextBelow(views.poses.size())];
    const double u = rng.NextUniform() * cam.width, v = rng.NextUniform() * cam.height;
    const double depth = std::cbrt(near3 + rng.NextUniform() * (far3 - near3));
    const Eigen::Vector3d in_cam(
        (u - cam.cx) / cam.fx * depth, (v - cam.cy) / cam.fy * depth, depth);
    const Eigen::Vector3d world = pose * in_cam;
    for (int a = 0; a < 3; ++a) {
      points.positions.push_back(static_cast<float>(world[a]));
      points.colors.push_back(0.5f);
    }
  }
  return points;
}

GaussianScene GaussiansFromPoints(const InitialPoints& points, int sh_degree) {
  const size_t n = points.size();
  PC_CHECK_INPUT(n >= 1, "initialisation found no points to start from");
  GaussianScene scene;
  scene.sh_degree = sh_degree;
  scene.Resize(n);
  std::fill(scene.sh.begin(), scene.sh.end(), 0.0f);
  const size_t k = static_cast<size_t>(scene.sh_coefficients());
  PointCloud cloud{&points.positions};
  using Tree = nanoflann::
      KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PointCloud>, PointCloud, 3>;
  Tree tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  tree.buildIndex();
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, n, 512), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i != r.end(); ++i) {
          // The point itself comes first at distance 0: ask for 4.
          std::uint32_t index[4];
          float distance2[4];
          const size_t found = tree.knnSearch(&points.positions[3 * i], 4, index, distance2);
          double mean = 0.0;
          int neighbours = 0;
          for (size_t j = 0; j < found; ++j) {
            if (index[j] == i) continue;
            if (neighbours == 3) break;
            mean += distance2[j];
            ++neighbours;
          }
          mean = neighbours > 0 ? mean / neighbours : 1e-2;
          const float log_scale = static_cast<float>(0.5 * std::log(std::max(mean, 1e-7)));
          for (int a = 0; a < 3; ++a) {
            scene.positions[3 * i + a] = points.positions[3 * i + a];
            scene.log_scales[3 * i + a] = log_scale;
            scene.sh[(3 * i + a) * k] =
                static_cast<float>((points.colors[3 * i + a] - 0.5) / kShC0);
          }
          scene.rotations[4 * i] = 1.0f;
          scene.rotations[4 * i + 1] = scene.rotations[4 * i + 2] = scene.rotations[4 * i + 3] =
              0.0f;
          scene.opacity_logits[i] = static_cast<float>(Logit(0.1));
        }
      });
  return scene;
}

double Psnr(const Image& render, const Image& target) {
  PC_CHECK_INPUT(render.data.size() == target.data.size() && !render.data.empty(),
                 "PSNR of images of different sizes ({}x{}x{} and {}x{}x{})",
                 render.width,
                 render.height,
                 render.channels,
                 target.width,
                 target.height,
                 target.channels);
  double sum = 0.0;
  for (size_t i = 0; i < render.data.size(); ++i) {
    const double d = std::clamp(double{render.data[i]}, 0.0, 1.0) - target.data[i];
    sum += d * d;
  }
  const double mse = sum / static_cast<double>(render.data.size());
  return mse > 0 ? 10.0 * std::log10(1.0 / mse) : 100.0;
}

struct Reconstruction::Impl {
  const TrainingViews& views;
  ReconstructOptions options;
  ReconstructSchedule schedule;
  double extent = 1.0;
  int iteration = 0;
  GaussianScene scene;
  GaussianScene adam_m, adam_v;  // Adam's moments, laid out as the scene
  // Density statistics since the last densification.
  std::vector<double> gradient_sum;  // [N] sum of |dL/d mean2d| in NDC units
  std::vector<std::uint32_t> seen;   // [N] views it was visible in
  std::vector<float> max_radius;     // [N] largest screen radius, pixels
  bool reset_done = false;           // an opacity reset has happened
  Timing timing;

  DifferentiableRasterizer raster;
  RasterImages images;
  SceneGradients gradients;
  TrainingLossWorkspace loss_workspace;
  Image loss_gradient;
  tbb::task_arena arena;

  Impl(const TrainingViews& v, const GaussianScene& initial, const ReconstructOptions& o)
      : views(v),
        options(o),
        schedule(ReconstructSchedule::For(o)),
        extent(SceneExtent(v.poses)),
        raster(RasterOptions{o.threads, o.background, 0.2}),
        arena(o.threads > 0 ? o.threads : tbb::task_arena::automatic) {
    options.Check();
    PC_CHECK_INPUT(!views.images.empty() && views.images.size() == views.poses.size(),
                   "reconstruction needs training views with images ({} images, {} poses)",
                   views.images.size(),
                   views.poses.size());
    for (size_t i = 0; i < views.images.size(); ++i) {
      const Image& image = views.images[i];
      PC_CHECK_INPUT(image.width == views.camera.width && image.height == views.camera.height &&
                         image.channels == 3,
                     "training image {} is {}x{}x{}, the camera {}x{}x3",
                     i,
                     image.width,
                     image.height,
                     image.channels,
                     views.camera.width,
                     views.camera.height);
    }
    scene = initial;
    if (scene.sh_degree != options.sh_degree) scene = WithShDegree(initial, options.sh_degree);
    adam_m = Zeros(scene);
    adam_v = Zeros(scene);
    ResetStatistics();
  }

  static GaussianScene WithShDegree(const GaussianScene& in, int degree) {
    GaussianScene out = in;
    out.sh_degree = degree;
    const size_t k_in = static_cast<size_t>(in.sh_coefficients());
    const size_t k_out = static_cast<size_t>(out.sh_coefficients());
    out.sh.assign(3 * k_out * in.size(), 0.0f);
    for (size_t i = 0; i < 3 * in.size(); ++i) {
      for (size_t j = 0; j < std::min(k_in, k_out); ++j)
        out.sh[i * k_out + j] = in.sh[i * k_in + j];
    }
    return out;
  }
  static GaussianScene Zeros(const GaussianScene& like) {
    GaussianScene z = like;
    ParameterArrays arrays = Arrays(&z);
    for (std::vector<float>* a : arrays.arrays) std::fill(a->begin(), a->end(), 0.0f);
    return z;
  }
  void ResetStatistics() {
    gradient_sum.assign(scene.size(), 0.0);
    seen.assign(scene.size(), 0);
    max_radius.assign(scene.size(), 0.0f);
  }

  int ActiveDegree() const { return std::min(options.sh_degree, iteration / schedule.sh_interval); }

  size_t ViewOf(int it) const {
    const size_t n = views.poses.size();
    const std::uint64_t epoch = static_cast<std::uint64_t>(it - 1) / n;
    std::vector<size_t> order(n);
    std::iota(order.begin(), order.end(), size_t{0});
    CounterRng rng(options.seed, kViewStream, epoch);
    for (size_t i = n; i > 1; --i) std::swap(order[i - 1], order[rng.NextBelow(i)]);
    return order[static_cast<size_t>(it - 1) % n];
  }

  void AdamStep();
  void Densify();
  void ResetOpacity();
  // Rebuilds every per-Gaussian array from `sources` (an index into the
  // current arrays per new Gaussian); new Gaussians (is_new) get zero moments.
  void Gather(const std::vector<std::uint32_t>& sources, const std::vector<std::uint8_t>& is_new);
};

void Reconstruction::Impl::AdamStep() {
  const int t = iteration;
  const double correction1 = 1.0 - std::pow(kAdamBeta1, t);
  const double correction2 = 1.0 - std::pow(kAdamBeta2, t);
  const double progress = std::clamp(static_cast<double>(t) / options.iterations, 0.0, 1.0);
  const double position_lr =
      extent * std::exp((1.0 - progress) * std::log(options.position_lr_init) +
                        progress * std::log(options.position_lr_final));
  const size_t k = static_cast<size_t>(scene.sh_coefficients());
  const bool visible_only = options.visible_adam;
  const std::vector<float>& radii = raster.radii();
  // PyTorch's form: p -= (lr / c1) m / (sqrt(v) / sqrt(c2) + eps), in float,
  // one Gaussian's `width` values at a time with a learning rate per column.
  const float b1 = static_cast<float>(kAdamBeta1), b2 = static_cast<float>(kAdamBeta2);
  const float inv_sqrt_c2 = static_cast<float>(1.0 / std::sqrt(correction2));
  const float eps = static_cast<float>(kAdamEpsilon);
  const auto update = [&](std::vector<float>& p,
                          std::vector<float>& m,
                          std::vector<float>& v,
                          const std::vector<float>& g,
                          size_t width,
                          const std::vector<double>& lr) {
    std::vector<float> step(width);
    for (size_t j = 0; j < width; ++j) step[j] = static_cast<float>(lr[j] / correction1);
    const size_t n = p.size() / width;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1024),
                      [&](const tbb::blocked_range<size_t>& r) {
                        for (size_t gaussian = r.begin(); gaussian != r.end(); ++gaussian) {
                          if (visible_only && radii[gaussian] <= 0.0f) continue;
                          const size_t base = gaussian * width;
                          for (size_t j = 0; j < width; ++j) {
                            const size_t i = base + j;
                            const float gi = g[i];
                            const float mi = b1 * m[i] + (1.0f - b1) * gi;
                            const float vi = b2 * v[i] + (1.0f - b2) * gi * gi;
                            m[i] = mi;
                            v[i] = vi;
                            p[i] -= step[j] * mi / (std::sqrt(vi) * inv_sqrt_c2 + eps);
                          }
                        }
                      });
  };
  std::vector<double> sh_lr(3 * k, options.sh_dc_lr / 20.0);
  for (size_t c = 0; c < 3; ++c) sh_lr[c * k] = options.sh_dc_lr;
  arena.execute([&] {
    update(scene.positions,
           adam_m.positions,
           adam_v.positions,
           gradients.positions,
           3,
           std::vector<double>(3, position_lr));
    update(scene.log_scales,
           adam_m.log_scales,
           adam_v.log_scales,
           gradients.log_scales,
           3,
           std::vector<double>(3, options.scale_lr));
    update(scene.rotations,
           adam_m.rotations,
           adam_v.rotations,
           gradients.rotations,
           4,
           std::vector<double>(4, options.rotation_lr));
    update(scene.opacity_logits,
           adam_m.opacity_logits,
           adam_v.opacity_logits,
           gradients.opacity_logits,
           1,
           std::vector<double>(1, options.opacity_lr));
    update(scene.sh, adam_m.sh, adam_v.sh, gradients.sh, 3 * k, sh_lr);
  });
}

void Reconstruction::Impl::Gather(const std::vector<std::uint32_t>& sources,
                                  const std::vector<std::uint8_t>& is_new) {
  const size_t n = sources.size();
  const auto gather = [&](GaussianScene& s, bool zero_new) {
    GaussianScene out;
    out.sh_degree = s.sh_degree;
    out.Resize(n);
    ParameterArrays in = Arrays(&s), to = Arrays(&out);
    for (int a = 0; a < 5; ++a) {
      const size_t w = in.widths[a];
      for (size_t i = 0; i < n; ++i) {
        float* dst = to.arrays[a]->data() + i * w;
        if (zero_new && is_new[i]) {
          std::fill(dst, dst + w, 0.0f);
        } else {
          const float* src = in.arrays[a]->data() + sources[i] * w;
          std::copy(src, src + w, dst);
        }
      }
    }
    s = std::move(out);
  };
  gather(scene, false);
  gather(adam_m, true);
  gather(adam_v, true);
}

void Reconstruction::Impl::Densify() {
  const size_t n = scene.size();
  const double threshold = options.densify_gradient_threshold;
  const double dense = options.percent_dense * extent;
  // Candidates by mean gradient, largest first (ties by index), limited by the cap.
  std::vector<std::uint32_t> candidates;
  std::vector<double> mean_gradient(n, 0.0);
  for (size_t i = 0; i < n; ++i) {
    mean_gradient[i] = seen[i] > 0 ? gradient_sum[i] / seen[i] : 0.0;
    if (mean_gradient[i] >= threshold) candidates.push_back(static_cast<std::uint32_t>(i));
  }
  std::stable_sort(candidates.begin(), candidates.end(), [&](std::uint32_t a, std::uint32_t b) {
    return mean_gradient[a] > mean_gradient[b];
  });
  const size_t budget = static_cast<size_t>(options.max_gaussians) > n
                            ? static_cast<size_t>(options.max_gaussians) - n
                            : 0;
  if (candidates.size() > budget) candidates.resize(budget);
  std::vector<std::uint8_t> action(n, 0);  // 1 clone, 2 split
  for (const std::uint32_t i : candidates) {
    const float* ls = &scene.log_scales[3 * i];
    const double max_scale = std::exp(double{std::max({ls[0], ls[1], ls[2]})});
    action[i] = max_scale <= dense ? 1 : 2;
  }
  // Prune: faint, and after the first opacity reset also too large on screen or in the scene.
  std::vector<std::uint8_t> prune(n, 0);
  for (size_t i = 0; i < n; ++i) {
    bool remove = Sigmoid(scene.opacity_logits[i]) < options.min_opacity;
    if (reset_done) {
      const float* ls = &scene.log_scales[3 * i];
      const double max_scale = std::exp(double{std::max({ls[0], ls[1], ls[2]})});
      remove = remove || max_radius[i] > options.max_screen_radius ||
               max_scale > options.max_world_scale * extent;
    }
    prune[i] = remove ? 1 : 0;
  }

  // Kept originals in order, then clones, then split children (graphdeco's order).
  std::vector<std::uint32_t> sources;
  std::vector<std::uint8_t> is_new;
  std::vector<std::uint32_t> children;
  for (size_t i = 0; i < n; ++i) {
    if (action[i] == 2 || prune[i]) continue;
    sources.push_back(static_cast<std::uint32_t>(i));
    is_new.push_back(0);
  }
  for (size_t i = 0; i < n; ++i) {
    if (action[i] == 1) {
      sources.push_back(static_cast<std::uint32_t>(i));
      is_new.push_back(1);
    }
  }
  const size_t first_child = sources.size();
  for (size_t i = 0; i < n; ++i) {
    if (action[i] != 2) continue;
    for (int c = 0; c < 2; ++c) {
      sources.push_back(static_cast<std::uint32_t>(i));
      is_new.push_back(1);
    }
    children.push_back(static_cast<std::uint32_t>(i));
  }
  Gather(sources, is_new);
  // Split children: positions drawn from the parent, scales / 1.6.
  CounterRng rng(options.seed, kSplitStream, static_cast<std::uint64_t>(iteration));
  for (size_t c = 0; c < 2 * children.size(); ++c) {
    const size_t i = first_child + c;
    const float* q = &scene.rotations[4 * i];
    Eigen::Quaterniond rotation(q[0], q[1], q[2], q[3]);
    rotation = rotation.norm() > 0 ? rotation.normalized() : Eigen::Quaterniond::Identity();
    Eigen::Vector3d sample;
    for (int a = 0; a < 3; ++a)
      sample[a] = NextNormal(rng) * std::exp(double{scene.log_scales[3 * i + a]});
    const Eigen::Vector3d offset = rotation.toRotationMatrix() * sample;
    for (int a = 0; a < 3; ++a) {
      scene.positions[3 * i + a] = static_cast<float>(scene.positions[3 * i + a] + offset[a]);
      scene.log_scales[3 * i + a] = static_cast<float>(scene.log_scales[3 * i + a] - std::log(1.6));
    }
  }
  ResetStatistics();
}

void Reconstruction::Impl::ResetOpacity() {
  const float ceiling = static_cast<float>(Logit(0.01));
  for (size_t i = 0; i < scene.size(); ++i) {
    scene.opacity_logits[i] = std::min(scene.opacity_logits[i], ceiling);
  }
  std::fill(adam_m.opacity_logits.begin(), adam_m.opacity_logits.end(), 0.0f);
  std::fill(adam_v.opacity_logits.begin(), adam_v.opacity_logits.end(), 0.0f);
  reset_done = true;
}

Reconstruction::Reconstruction(const TrainingViews& views,
                               const GaussianScene& initial,
                               const ReconstructOptions& options)
    : impl_(std::make_unique<Impl>(views, initial, options)) {}
Reconstruction::~Reconstruction() = default;

int Reconstruction::iteration() const { return impl_->iteration; }
bool Reconstruction::done() const { return impl_->iteration >= impl_->options.iterations; }
const GaussianScene& Reconstruction::scene() const { return impl_->scene; }
const ReconstructSchedule& Reconstruction::schedule() const { return impl_->schedule; }
const Reconstruction::Timing& Reconstruction::timing() const { return impl_->timing; }

IterationStats Reconstruction::Step() {
  Impl& s = *impl_;
  const int it = s.iteration + 1;
  const size_t view = s.ViewOf(it);
  const Image& target = s.views.images[view];
  Stopwatch watch;
  s.raster.Forward(s.scene, s.ActiveDegree(), s.views.poses[view], s.views.camera, &s.images);
  s.timing.forward += watch.Lap();
  const TrainingLoss loss = ComputeTrainingLoss(
      s.images.rgb, target, s.options.lambda_dssim, &s.loss_gradient, &s.loss_workspace);
  s.timing.loss += watch.Lap();
  s.raster.Backward(s.loss_gradient.data.data(), nullptr, nullptr, &s.gradients);
  s.timing.backward += watch.Lap();

  s.iteration = it;
  s.AdamStep();
  s.timing.optimizer += watch.Lap();

  if (it < s.schedule.densify_until) {
    const double half_w = 0.5 * s.views.camera.width, half_h = 0.5 * s.views.camera.height;
    const std::vector<float>& radii = s.raster.radii();
    for (size_t i = 0; i < s.scene.size(); ++i) {
      if (radii[i] <= 0.0f) continue;
      const double gx = s.gradients.mean2d[2 * i] * half_w;
      const double gy = s.gradients.mean2d[2 * i + 1] * half_h;
      s.gradient_sum[i] += std::sqrt(gx * gx + gy * gy);
      ++s.seen[i];
      s.max_radius[i] = std::max(s.max_radius[i], radii[i]);
    }
    if (it > s.schedule.densify_from && it % s.schedule.densify_interval == 0) s.Densify();
    if (it % s.schedule.opacity_reset_interval == 0) s.ResetOpacity();
  }
  s.timing.density += watch.Lap();

  IterationStats stats;
  stats.iteration = it;
  stats.loss = loss.loss;
  stats.psnr = Psnr(s.images.rgb, target);
  stats.gaussians = s.scene.size();
  return stats;
}

namespace {

constexpr char kCheckpointMagic[8] = {'P', 'C', 'R', 'E', 'C', 'O', 'N', '1'};

// The options and views a checkpoint belongs to, as text: every option but
// the thread count (the results never depend on it, so a resume may change
// it), the whole camera, every pose exactly and a digest of the images.
std::string RunIdentity(const ReconstructOptions& options, const TrainingViews& views) {
  ReconstructOptions settings = options;
  settings.threads = 0;
  // The views are undistorted when they are loaded (LoadTrainingViews): the
  // camera is a pinhole without distortion.
  const Intrinsics& c = views.camera;
  std::string text = fmt::format("options {} camera pinhole fx={} fy={} cx={} cy={} size={}x{}",
                                 SerializeOptions(settings),
                                 c.fx,
                                 c.fy,
                                 c.cx,
                                 c.cy,
                                 c.width,
                                 c.height);
  fmt::format_to(std::back_inserter(text), " views {}", views.images.size());
  for (const Pose& pose : views.poses) {
    const Eigen::Quaterniond& q = pose.rotation;
    const Eigen::Vector3d& t = pose.translation;
    fmt::format_to(std::back_inserter(text),
                   " q={},{},{},{} t={},{},{}",
                   q.w(),
                   q.x(),
                   q.y(),
                   q.z(),
                   t.x(),
                   t.y(),
                   t.z());
  }
  // A digest of the images: resuming on other frames is refused.
  std::uint64_t digest = 0;
  for (const Image& image : views.images) {
    for (size_t i = 0; i < image.data.size(); i += 97) {
      std::uint32_t bits;
      std::memcpy(&bits, &image.data[i], sizeof(bits));
      digest = MixBits(digest ^ bits);
    }
  }
  fmt::format_to(std::back_inserter(text), " digest {}", digest);
  return text;
}

template <class T>
void Put(std::string* out, const T& value) {
  out->append(reinterpret_cast<const char*>(&value), sizeof(T));
}
template <class T>
void PutVector(std::string* out, const std::vector<T>& values) {
  Put(out, static_cast<std::uint64_t>(values.size()));
  out->append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(T));
}

class Reader {
 public:
  Reader(std::string_view bytes, std::string name) : bytes_(bytes), name_(std::move(name)) {}
  template <class T>
  T Get() {
    T value;
    Take(&value, sizeof(T));
    return value;
  }
  template <class T>
  std::vector<T> GetVector(std::uint64_t expected) {
    const auto n = Get<std::uint64_t>();
    PC_CHECK_INPUT(
        n == expected, "{}: an array holds {} values where {} were expected", name_, n, expected);
    std::vector<T> values(n);
    Take(values.data(), n * sizeof(T));
    return values;
  }
  void Take(void* out, size_t n) {
    PC_CHECK_INPUT(
        offset_ + n <= bytes_.size(), "{}: the checkpoint ends early (truncated?)", name_);
    std::memcpy(out, bytes_.data() + offset_, n);
    offset_ += n;
  }
  size_t offset() const { return offset_; }

 private:
  std::string_view bytes_;
  std::string name_;
  size_t offset_ = 0;
};

}  // namespace

void Reconstruction::SaveCheckpoint(const std::filesystem::path& path) const {
  const Impl& s = *impl_;
  std::string out(kCheckpointMagic, sizeof(kCheckpointMagic));
  const std::string identity = RunIdentity(s.options, s.views);
  PutVector(&out, std::vector<char>(identity.begin(), identity.end()));
  Put(&out, static_cast<std::int64_t>(s.iteration));
  Put(&out, static_cast<std::uint8_t>(s.reset_done));
  Put(&out, static_cast<std::uint64_t>(s.scene.size()));
  for (const GaussianScene* g : {&s.scene, &s.adam_m, &s.adam_v}) {
    ParameterArrays arrays = Arrays(const_cast<GaussianScene*>(g));
    for (const std::vector<float>* a : arrays.arrays) PutVector(&out, *a);
  }
  PutVector(&out, s.gradient_sum);
  PutVector(&out, s.seen);
  PutVector(&out, s.max_radius);
  WriteFileAtomic(path, out);
}

void Reconstruction::LoadCheckpoint(const std::filesystem::path& path) {
  Impl& s = *impl_;
  const std::string bytes = ReadTextFile(path);
  const std::string name = path.string();
  Reader in(bytes, name);
  char magic[sizeof(kCheckpointMagic)];
  in.Take(magic, sizeof(magic));
  PC_CHECK_INPUT(std::memcmp(magic, kCheckpointMagic, sizeof(magic)) == 0,
                 "{}: not a reconstruction checkpoint",
                 name);
  const std::string identity = RunIdentity(s.options, s.views);
  const auto stored_size = in.Get<std::uint64_t>();
  // Poses take about 200 bytes each: room for hundreds of thousands of frames.
  PC_CHECK_INPUT(stored_size < (1u << 27), "{}: not a reconstruction checkpoint", name);
  std::string stored(stored_size, '\0');
  in.Take(stored.data(), stored_size);
  PC_CHECK_INPUT(stored == identity,
                 "{}: the checkpoint belongs to a run with other settings, camera, poses or "
                 "frames; delete it to start over",
                 name);
  const auto iteration = in.Get<std::int64_t>();
  const auto reset_done = in.Get<std::uint8_t>();
  const auto n = in.Get<std::uint64_t>();
  PC_CHECK_INPUT(iteration >= 0 && iteration <= s.options.iterations && n < (1ull << 32),
                 "{}: the checkpoint's header is out of range",
                 name);
  GaussianScene restored[3];
  for (GaussianScene& g : restored) {
    g.sh_degree = s.options.sh_degree;
    ParameterArrays arrays = Arrays(&g);
    for (int a = 0; a < 5; ++a) *arrays.arrays[a] = in.GetVector<float>(n * arrays.widths[a]);
  }
  s.gradient_sum = in.GetVector<double>(n);
  s.seen = in.GetVector<std::uint32_t>(n);
  s.max_radius = in.GetVector<float>(n);
  PC_CHECK_INPUT(in.offset() == bytes.size(), "{}: data after the end of the checkpoint", name);
  s.scene = std::move(restored[0]);
  s.adam_m = std::move(restored[1]);
  s.adam_v = std::move(restored[2]);
  s.iteration = static_cast<int>(iteration);
  s.reset_done = reset_done != 0;
}

GaussianScene RunReconstruction(const TrainingViews& views,
                                const GaussianScene& initial,
                                const ReconstructOptions& options,
                                const TrainingRun& run,
                                Reconstruction::Timing* timing) {
  Reconstruction training(views, initial, options);
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!run.checkpoint.empty() && fs::exists(run.checkpoint, ec)) {
    try {
      training.LoadCheckpoint(run.checkpoint);
      spdlog::info("reconstruct: resuming from {} at iteration {}",
                   run.checkpoint.string(),
                   training.iteration());
    } catch (const InputError& e) {
      if (!run.restart_foreign) throw;
      spdlog::warn("reconstruct: {}; starting over", e.what());
      fs::remove(run.checkpoint, ec);
    }
  }
  ProgressBar progress("reconstruct", options.iterations - training.iteration());
  double psnr_sum = 0;
  int psnr_count = 0;
  const int log_every = std::max(1, options.iterations / 10);
  while (!training.done()) {
    const IterationStats stats = training.Step();
    psnr_sum += stats.psnr;
    ++psnr_count;
    progress.SetStatus(fmt::format(
        "loss {:.4f} PSNR {:.2f} dB, {} Gaussians", stats.loss, stats.psnr, stats.gaussians));
    progress.Advance();
    if (stats.iteration % log_every == 0) {
      spdlog::info(
          "reconstruct: iteration {}: {} Gaussians, training PSNR {:.2f} dB (mean of the "
          "last {})",
          stats.iteration,
          stats.gaussians,
          psnr_sum / psnr_count,
          psnr_count);
      psnr_sum = 0;
      psnr_count = 0;
    }
    if (run.on_iteration) run.on_iteration(stats, training);
    if (!run.checkpoint.empty() && run.checkpoint_every > 0 &&
        stats.iteration % run.checkpoint_every == 0 && !training.done()) {
      training.SaveCheckpoint(run.checkpoint);
    }
  }
  progress.Finish();
  if (!run.checkpoint.empty()) fs::remove(run.checkpoint, ec);
  if (timing != nullptr) *timing = training.timing();
  return training.scene();
}

ViewQuality EvaluateViews(const GaussianScene& scene,
                          const TrainingViews& views,
                          const std::array<float, 3>& background,
                          int threads,
                          const std::function<void(size_t, const Image&)>& on_render) {
  DifferentiableRasterizer raster(RasterOptions{threads, background, 0.2});
  RasterImages images;
  ViewQuality quality;
  for (size_t i = 0; i < views.images.size(); ++i) {
    raster.Forward(scene, scene.sh_degree, views.poses[i], views.camera, &images);
    for (float& v : images.rgb.data) v = std::clamp(v, 0.0f, 1.0f);
    quality.psnr += Psnr(images.rgb, views.images[i]);
    quality.ssim += GraphdecoSsim(images.rgb, views.images[i]);
    if (on_render) on_render(i, images.rgb);
  }
  if (!views.images.empty()) {
    quality.psnr /= static_cast<double>(views.images.size());
    quality.ssim /= static_cast<double>(views.images.size());
  }
  return quality;
}

}  // namespace posecompass
