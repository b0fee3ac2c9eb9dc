#include "posecompass/regressor/common/training.h"

namespace posecompass {

Pose MeanPose(const std::vector<Pose>& poses) {
  Pose mean;
  if (poses.empty()) return mean;
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  const Eigen::Vector4d reference = poses.front().rotation.coeffs();
  for (const Pose& pose : poses) {
    const Eigen::Vector4d q = pose.rotation.coeffs();
    sum += q.dot(reference) < 0 ? Eigen::Vector4d(-q) : q;
    mean.translation += pose.translation;
  }
  mean.translation /= static_cast<double>(poses.size());
  mean.rotation = Eigen::Quaterniond(sum.normalized());
  return mean;
}

}  // namespace posecompass
