#include "posecompass/geometry/pose.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "posecompass/util/error.h"

namespace posecompass {

Eigen::Matrix4d Pose::ToMatrix() const {
  Eigen::Matrix4d matrix = Eigen::Matrix4d::Identity();
  matrix.topLeftCorner<3, 3>() = RotationMatrix();
  matrix.topRightCorner<3, 1>() = translation;
  return matrix;
}

Pose Pose::FromMatrix(const Eigen::Matrix4d& a_from_b) {
  Pose pose;
  pose.rotation = Eigen::Quaterniond(Eigen::Matrix3d(a_from_b.topLeftCorner<3, 3>())).normalized();
  pose.translation = a_from_b.topRightCorner<3, 1>();
  return pose;
}

Pose Pose::Inverse() const {
  Pose inverse;
  inverse.rotation = rotation.conjugate();
  inverse.translation = -(inverse.rotation * translation);
  return inverse;
}

Pose Pose::operator*(const Pose& b_from_c) const {
  Pose a_from_c;
  a_from_c.rotation = (rotation * b_from_c.rotation).normalized();
  a_from_c.translation = rotation * b_from_c.translation + translation;
  return a_from_c;
}

Eigen::Vector3d Pose::operator*(const Eigen::Vector3d& p_in_b) const {
  return rotation * p_in_b + translation;
}

double GeodesicAngle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  const double dot = std::min(1.0, std::abs(a.coeffs().dot(b.coeffs())));
  return 2.0 * std::acos(dot);
}

double HybridDistance(const Pose& a, const Pose& b, double sigma_t, double lambda) {
  return (a.translation - b.translation).norm() / sigma_t +
         lambda * GeodesicAngle(a.rotation, b.rotation);
}

double ComputeSigmaT(const std::vector<Pose>& poses) {
  if (poses.size() < 2) return 0.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Pose& pose : poses) mean += pose.translation;
  mean /= static_cast<double>(poses.size());
  double sum = 0.0;
  for (const Pose& pose : poses) sum += (pose.translation - mean).squaredNorm();
  return std::sqrt(sum / (3.0 * static_cast<double>(poses.size())));
}

Eigen::Matrix3d EulerZyxRotation(double a, double b, double c) {
  return (Eigen::AngleAxisd(c, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(b, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Pose PerturbPose(const Pose& world_from_cam,
                 const Eigen::Vector3d& offset_in_world,
                 double a,
                 double b,
                 double c) {
  Pose perturbed;
  perturbed.rotation =
      (world_from_cam.rotation * Eigen::Quaterniond(EulerZyxRotation(a, b, c))).normalized();
  perturbed.translation = world_from_cam.translation + offset_in_world;
  return perturbed;
}

Eigen::Quaterniond CanonicalQuaternion(const Eigen::Quaterniond& q) {
  if (q.w() < 0.0) return Eigen::Quaterniond(-q.w(), -q.x(), -q.y(), -q.z());
  return q;
}

Eigen::Quaterniond NormalizeQuaternionChecked(const Eigen::Quaterniond& q, std::string_view where) {
  PC_CHECK_INPUT(q.coeffs().allFinite(), "{}: quaternion holds NaN or Inf", where);
  const double norm = q.norm();
  PC_CHECK_INPUT(std::abs(norm - 1.0) <= kRotationTolerance,
                 "{}: quaternion norm {} is off 1 by more than {}",
                 where,
                 norm,
                 kRotationTolerance);
  // A quaternion that is unit to rounding is kept bit for bit, so a written
  // file reads back as the same doubles.
  if (std::abs(norm - 1.0) <= 4 * std::numeric_limits<double>::epsilon()) return q;
  return q.normalized();
}

Eigen::Quaterniond RotationFromMatrixChecked(const Eigen::Matrix3d& rotation,
                                             std::string_view where) {
  PC_CHECK_INPUT(rotation.allFinite(), "{}: rotation holds NaN or Inf", where);
  const double error =
      (rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  PC_CHECK_INPUT(error <= kRotationTolerance,
                 "{}: rotation is not orthonormal (max |R^T R - I| = {:.3g} > {})",
                 where,
                 error,
                 kRotationTolerance);
  PC_CHECK_INPUT(
      rotation.determinant() > 0.0, "{}: rotation has determinant < 0 (a reflection)", where);
  return Eigen::Quaterniond(rotation).normalized();
}

}  // namespace posecompass
