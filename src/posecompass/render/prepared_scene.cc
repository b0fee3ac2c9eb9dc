#include "posecompass/render/prepared_scene.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

constexpr double kMinOpacity = 1.0 / 255.0;

double Sigmoid(double logit) { return 1.0 / (1.0 + std::exp(-logit)); }

void CheckSizes(const GaussianScene& scene) {
  PC_CHECK_INPUT(scene.sh_degree >= 0 && scene.sh_degree <= 3,
                 "scene: SH degree {} is outside 0..3",
                 scene.sh_degree);
  const size_t n = scene.size();
  PC_CHECK_INPUT(scene.positions.size() == 3 * n && scene.log_scales.size() == 3 * n &&
                     scene.rotations.size() == 4 * n &&
                     scene.sh.size() == 3 * static_cast<size_t>(scene.sh_coefficients()) * n,
                 "scene: array sizes do not match {} Gaussians of SH degree {}",
                 n,
                 scene.sh_degree);
}

// Sigma = R S^2 R^T in double; returns xx xy xz yy yz zz.
Eigen::Matrix<double, 6, 1> Covariance(const float* log_scale, const float* rotation) {
  Eigen::Quaterniond q(rotation[0], rotation[1], rotation[2], rotation[3]);
  const double norm = q.norm();
  if (!(norm > 0.0) || !std::isfinite(norm)) {
    q = Eigen::Quaterniond::Identity();
  } else {
    q.coeffs() /= norm;
  }
  const Eigen::Matrix3d r = q.toRotationMatrix();
  const Eigen::Vector3d scale(std::exp(double{log_scale[0]}),
                              std::exp(double{log_scale[1]}),
                              std::exp(double{log_scale[2]}));
  const Eigen::Matrix3d m = r * scale.asDiagonal();
  const Eigen::Matrix3d sigma = m * m.transpose();
  Eigen::Matrix<double, 6, 1> out;
  out << sigma(0, 0), sigma(0, 1), sigma(0, 2), sigma(1, 1), sigma(1, 2), sigma(2, 2);
  return out;
}

}  // namespace

PreparedScene::PreparedScene(const GaussianScene& scene) {
  CheckSizes(scene);
  source_size_ = scene.size();
  sh_degree_ = scene.sh_degree;
  const int coefficients = scene.sh_coefficients();
  fields_ = kSh + 3 * coefficients;

  source_index_.reserve(source_size_);
  for (size_t i = 0; i < source_size_; ++i) {
    if (Sigmoid(scene.opacity_logits[i]) >= kMinOpacity) {
      source_index_.push_back(static_cast<std::uint32_t>(i));
    }
  }
  count_ = source_index_.size();
  padded_ = (count_ + kPadding - 1) / kPadding * kPadding;
  data_.assign(padded_ / kBlock * static_cast<size_t>(fields_), Lanes{});

  for (size_t i = 0; i < count_; ++i) {
    const size_t s = source_index_[i];
    const auto set = [&](int field, double v) {
      data_[(i / kBlock) * static_cast<size_t>(fields_) + static_cast<size_t>(field)]
          .values[i % kBlock] = static_cast<float>(v);
    };
    for (int a = 0; a < 3; ++a) set(kX + a, scene.positions[3 * s + a]);
    const Eigen::Matrix<double, 6, 1> cov =
        Covariance(&scene.log_scales[3 * s], &scene.rotations[4 * s]);
    for (int e = 0; e < 6; ++e) set(kCovXX + e, cov[e]);
    const double opacity = Sigmoid(scene.opacity_logits[s]);
    set(kOpacity, opacity);
    set(kLog255Opacity, std::max(0.0, std::log(255.0 * opacity)));
    for (int c = 0; c < 3; ++c) {
      for (int k = 0; k < coefficients; ++k) {
        set(ShField(k, c), scene.sh[(s * 3 + c) * static_cast<size_t>(coefficients) + k]);
      }
    }
  }
}

size_t PreparedScene::MemoryBytes() const {
  return data_.capacity() * sizeof(Lanes) + source_index_.capacity() * sizeof(std::uint32_t);
}

}  // namespace posecompass
