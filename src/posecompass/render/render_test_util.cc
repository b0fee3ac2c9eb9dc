#include "posecompass/render/render_test_util.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

namespace posecompass::render_test {
namespace {

constexpr double kSh0 = 0.28209479177387814;

double Logit(double p) { return std::log(p / (1.0 - p)); }

}  // namespace

GaussianScene RandomScene(std::uint32_t seed, size_t n, int sh_degree) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  GaussianScene scene;
  scene.sh_degree = sh_degree;
  scene.Resize(n);
  const int k = scene.sh_coefficients();
  for (size_t i = 0; i < n; ++i) {
    const double z = 2.0 + 6.0 * unit(rng);
    scene.positions[3 * i + 0] = static_cast<float>((unit(rng) - 0.5) * 1.4 * z);
    scene.positions[3 * i + 1] = static_cast<float>((unit(rng) - 0.5) * 1.1 * z);
    scene.positions[3 * i + 2] = static_cast<float>(z);
    for (int a = 0; a < 3; ++a) {
      scene.log_scales[3 * i + a] = static_cast<float>(std::log(0.01 + 0.29 * unit(rng)));
    }
    for (int a = 0; a < 4; ++a) scene.rotations[4 * i + a] = static_cast<float>(normal(rng));
    const double r = unit(rng);
    if (r < 0.02) {
      scene.opacity_logits[i] = std::numeric_limits<float>::infinity();
    } else if (r < 0.04) {
      scene.opacity_logits[i] = -std::numeric_limits<float>::infinity();
    } else {
      scene.opacity_logits[i] = static_cast<float>(-4.0 + 9.0 * unit(rng));
    }
    for (int c = 0; c < 3; ++c) {
      for (int j = 0; j < k; ++j) {
        scene.sh[(i * 3 + c) * k + j] = static_cast<float>(normal(rng) * (j == 0 ? 0.8 : 0.25));
      }
    }
  }
  return scene;
}

void AddGaussian(GaussianScene* scene,
                 double x,
                 double y,
                 double z,
                 double scale,
                 double opacity,
                 const double color[3]) {
  scene->positions.insert(scene->positions.end(),
                          {static_cast<float>(x), static_cast<float>(y), static_cast<float>(z)});
  const float log_scale = static_cast<float>(std::log(scale));
  scene->log_scales.insert(scene->log_scales.end(), {log_scale, log_scale, log_scale});
  scene->rotations.insert(scene->rotations.end(), {1.0f, 0.0f, 0.0f, 0.0f});
  scene->opacity_logits.push_back(opacity >= 1.0 ? std::numeric_limits<float>::infinity()
                                                 : static_cast<float>(Logit(opacity)));
  for (int c = 0; c < 3; ++c) scene->sh.push_back(static_cast<float>((color[c] - 0.5) / kSh0));
}

GaussianScene SingleGaussian(
    double x, double y, double z, double scale, double opacity, const double color[3]) {
  GaussianScene scene;
  scene.sh_degree = 0;
  AddGaussian(&scene, x, y, z, scale, opacity, color);
  return scene;
}

Intrinsics TestCamera(int width, int height, double focal) {
  return Intrinsics{focal, focal, width / 2.0, height / 2.0, width, height};
}

Pose LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = (-up).cross(z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = z;
  Pose pose;
  pose.rotation = Eigen::Quaterniond(r).normalized();
  pose.translation = eye;
  return pose;
}

double FractionWithin(const Image& a, const std::vector<double>& b, double tolerance) {
  if (a.data.size() != b.size() || b.empty()) return 0.0;
  size_t within = 0;
  for (size_t i = 0; i < b.size(); ++i) {
    if (std::abs(double{a.data[i]} - b[i]) <= tolerance) ++within;
  }
  return static_cast<double>(within) / static_cast<double>(b.size());
}

double MaxAbsDifference(const Image& a, const std::vector<double>& b) {
  double worst = 0.0;
  for (size_t i = 0; i < b.size() && i < a.data.size(); ++i) {
    worst = std::max(worst, std::abs(double{a.data[i]} - b[i]));
  }
  return worst;
}

bool SameBits(const Image& a, const Image& b) {
  return a.width == b.width && a.height == b.height && a.channels == b.channels &&
         a.data.size() == b.data.size() &&
         std::memcmp(a.data.data(), b.data.data(), a.data.size() * sizeof(float)) == 0;
}

std::filesystem::path SharedData() { return POSECOMPASS_SHARED_DATA; }

}  // namespace posecompass::render_test
