#include "posecompass/render/reference_renderer.h"

#include <tbb/parallel_for.h>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "posecompass/scene/sh_basis.h"

namespace posecompass {
namespace {

struct Splat {
  double mean_x, mean_y;
  double inv_a, inv_b, inv_c;  // Sigma2d^-1 = [inv_a inv_b; inv_b inv_c]
  double opacity;
  double radius2;  // squared radius of a circle holding alpha >= 1/255
  double depth;
  std::array<double, 3> color;
  size_t index;
};

template <typename Scalar>
std::array<double, 3> ShColor(int degree, const Scalar* sh, const double dir[3]) {
  const int k = (degree + 1) * (degree + 1);
  const double x = dir[0], y = dir[1], z = dir[2];
  std::vector<double> basis(static_cast<size_t>(k));
  sh::Basis(degree, x, y, z, basis.data());
  std::array<double, 3> color{};
  for (int c = 0; c < 3; ++c) {
    double sum = 0.0;
    for (int j = 0; j < k; ++j) sum += basis[j] * sh[c * k + j];
    color[c] = std::max(0.0, sum + 0.5);
  }
  return color;
}

}  // namespace

std::array<double, 3> ReferenceShColor(int degree, const float* sh, const double dir[3]) {
  return ShColor(degree, sh, dir);
}

std::array<double, 3> ReferenceShColor(int degree, const double* sh, const double dir[3]) {
  return ShColor(degree, sh, dir);
}

ReferenceGaussians ToReferenceGaussians(const GaussianScene& scene) {
  const auto to_double = [](const std::vector<float>& values) {
    return std::vector<double>(values.begin(), values.end());
  };
  ReferenceGaussians copy;
  copy.sh_degree = scene.sh_degree;
  copy.positions = to_double(scene.positions);
  copy.log_scales = to_double(scene.log_scales);
  copy.rotations = to_double(scene.rotations);
  copy.opacity_logits = to_double(scene.opacity_logits);
  copy.sh = to_double(scene.sh);
  return copy;
}

ReferenceImage ReferenceRender(const GaussianScene& scene,
                               const Pose& world_from_cam,
                               const Intrinsics& camera,
                               const std::array<double, 3>& background,
                               double near_plane) {
  return ReferenceRender(
      ToReferenceGaussians(scene), world_from_cam, camera, background, near_plane);
}

ReferenceImage ReferenceRender(const ReferenceGaussians& scene,
                               const Pose& world_from_cam,
                               const Intrinsics& camera,
                               const std::array<double, 3>& background,
                               double near_plane) {
  const Pose cam_from_world = world_from_cam.Inverse();
  const Eigen::Matrix3d w = cam_from_world.RotationMatrix();
  const int k = scene.sh_coefficients();
  const double limit_x = 1.3 * camera.width / (2.0 * camera.fx);
  const double limit_y = 1.3 * camera.height / (2.0 * camera.fy);

  std::vector<Splat> splats;
  for (size_t i = 0; i < scene.size(); ++i) {
    const double opacity = 1.0 / (1.0 + std::exp(-scene.opacity_logits[i]));
    if (opacity < 1.0 / 255.0) continue;
    const Eigen::Vector3d p(
        scene.positions[3 * i], scene.positions[3 * i + 1], scene.positions[3 * i + 2]);
    const Eigen::Vector3d v = cam_from_world * p;
    if (v.z() <= near_plane) continue;
    Eigen::Quaterniond q(scene.rotations[4 * i],
                         scene.rotations[4 * i + 1],
                         scene.rotations[4 * i + 2],
                         scene.rotations[4 * i + 3]);
    q = q.norm() > 0 ? q.normalized() : Eigen::Quaterniond::Identity();
    const Eigen::Vector3d s(std::exp(scene.log_scales[3 * i]),
                            std::exp(scene.log_scales[3 * i + 1]),
                            std::exp(scene.log_scales[3 * i + 2]));
    const Eigen::Matrix3d rs = q.toRotationMatrix() * s.asDiagonal();
    const Eigen::Matrix3d sigma = rs * rs.transpose();
    const double tx = std::clamp(v.x() / v.z(), -limit_x, limit_x) * v.z();
    const double ty = std::clamp(v.y() / v.z(), -limit_y, limit_y) * v.z();
    Eigen::Matrix<double, 2, 3> j;
    j << camera.fx / v.z(), 0, -camera.fx * tx / (v.z() * v.z()), 0, camera.fy / v.z(),
        -camera.fy * ty / (v.z() * v.z());
    Eigen::Matrix2d cov = j * w * sigma * w.transpose() * j.transpose();
    cov(0, 0) += 0.3;
    cov(1, 1) += 0.3;
    const double det = cov.determinant();
    if (!(det > 0)) continue;
    Splat splat;
    splat.mean_x = camera.fx * v.x() / v.z() + camera.cx;
    splat.mean_y = camera.fy * v.y() / v.z() + camera.cy;
    splat.inv_a = cov(1, 1) / det;
    splat.inv_b = -cov(0, 1) / det;
    splat.inv_c = cov(0, 0) / det;
    splat.opacity = opacity;
    const double lambda_max = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov).eigenvalues()(1);
    splat.radius2 = (2.0 * std::log(255.0 * opacity) + 0.01) * lambda_max * 1.01;
    splat.depth = v.z();
    Eigen::Vector3d dir = p - world_from_cam.translation;
    dir.normalize();
    const double d[3] = {dir.x(), dir.y(), dir.z()};
    splat.color = ReferenceShColor(scene.sh_degree, &scene.sh[i * 3 * static_cast<size_t>(k)], d);
    splat.index = i;
    splats.push_back(splat);
  }
  std::sort(splats.begin(), splats.end(), [](const Splat& a, const Splat& b) {
    return a.depth != b.depth ? a.depth < b.depth : a.index < b.index;
  });

  ReferenceImage image;
  image.width = camera.width;
  image.height = camera.height;
  const size_t pixels = static_cast<size_t>(camera.width) * camera.height;
  image.rgb.assign(3 * pixels, 0.0);
  image.alpha.assign(pixels, 0.0);
  image.depth.assign(pixels, 0.0);
  image.blends.assign(pixels, 0);
  // Per row, the splats whose circle reaches it, still in depth order: a plain
  // speed-up that skips only splats that cannot reach alpha 1/255 on the row.
  std::vector<std::vector<const Splat*>> rows(static_cast<size_t>(camera.height));
  for (const Splat& g : splats) {
    const double r = std::sqrt(g.radius2);
    const int y0 = std::max(0, static_cast<int>(std::floor(g.mean_y - r - 0.5)));
    const int y1 = std::min(camera.height - 1, static_cast<int>(std::ceil(g.mean_y + r - 0.5)));
    for (int y = y0; y <= y1; ++y) rows[y].push_back(&g);
  }
  tbb::parallel_for(0, camera.height, [&](int y) {
    for (int x = 0; x < camera.width; ++x) {
      double t = 1.0, depth = 0.0;
      std::array<double, 3> color{};
      int blends = 0;
      for (const Splat* splat : rows[y]) {
        const Splat& g = *splat;
        const double dx = g.mean_x - (x + 0.5), dy = g.mean_y - (y + 0.5);
        if (dx * dx + dy * dy > g.radius2) continue;  // alpha < 1/255 there
        const double power = -0.5 * (g.inv_a * dx * dx + g.inv_c * dy * dy) - g.inv_b * dx * dy;
        if (power > 0) continue;
        const double alpha = std::min(0.99, g.opacity * std::exp(power));
        if (alpha < 1.0 / 255.0) continue;
        const double next_t = t * (1.0 - alpha);
        if (next_t < 1e-4) break;
        for (int c = 0; c < 3; ++c) color[c] += g.color[c] * alpha * t;
        depth += g.depth * alpha * t;
        t = next_t;
        ++blends;
      }
      const size_t i = static_cast<size_t>(y) * camera.width + x;
      for (int c = 0; c < 3; ++c) image.rgb[3 * i + c] = color[c] + t * background[c];
      image.alpha[i] = 1.0 - t;
      image.depth[i] = depth / std::max(1.0 - t, 1e-10);
      image.blends[i] = blends;
    }
  });
  image.total_blends = std::accumulate(image.blends.begin(), image.blends.end(), std::uint64_t{0});
  return image;
}

}  // namespace posecompass
