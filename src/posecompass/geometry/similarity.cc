#include "posecompass/geometry/similarity.h"

#include <cmath>

#include "posecompass/util/error.h"

namespace posecompass {

Similarity Similarity::FromMatrix(const Eigen::Matrix4d& matrix, std::string_view where) {
  PC_CHECK_INPUT(matrix.allFinite(), "{}: matrix holds NaN or Inf", where);
  PC_CHECK_INPUT(matrix.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1), 1e-9),
                 "{}: the last row of a similarity must be 0 0 0 1",
                 where);
  const Eigen::Matrix3d scaled = matrix.topLeftCorner<3, 3>();
  const double determinant = scaled.determinant();
  PC_CHECK_INPUT(determinant > 0, "{}: the 3x3 block must have a positive determinant", where);
  Similarity similarity;
  similarity.scale = std::cbrt(determinant);
  similarity.rotation_translation.rotation =
      RotationFromMatrixChecked(scaled / similarity.scale, where);
  similarity.rotation_translation.translation = matrix.topRightCorner<3, 1>();
  return similarity;
}

Eigen::Matrix4d Similarity::ToMatrix() const {
  Eigen::Matrix4d matrix = rotation_translation.ToMatrix();
  matrix.topLeftCorner<3, 3>() *= scale;
  return matrix;
}

bool Similarity::IsIdentity() const {
  return scale == 1.0 && rotation_translation.translation.isZero(0.0) &&
         rotation_translation.rotation.coeffs() == Eigen::Quaterniond::Identity().coeffs();
}

Eigen::Vector3d Similarity::operator*(const Eigen::Vector3d& p_in_a) const {
  return scale * (rotation_translation.rotation * p_in_a) + rotation_translation.translation;
}

Pose Similarity::TransformPose(const Pose& a_from_cam) const {
  Pose b_from_cam;
  b_from_cam.rotation = (rotation_translation.rotation * a_from_cam.rotation).normalized();
  b_from_cam.translation = *this * a_from_cam.translation;
  return b_from_cam;
}

}  // namespace posecompass
