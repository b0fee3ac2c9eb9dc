#include "posecompass/geometry/pose.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "posecompass/geometry/camera.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

constexpr int kTrials = 2000;

Eigen::Quaterniond RandomRotation(std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  Eigen::Quaterniond q(normal(rng), normal(rng), normal(rng), normal(rng));
  return q.normalized();
}

Pose RandomPose(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uniform(-10.0, 10.0);
  Pose pose;
  pose.rotation = RandomRotation(rng);
  pose.translation = Eigen::Vector3d(uniform(rng), uniform(rng), uniform(rng));
  return pose;
}

// Translation difference plus the quaternion difference (sign-aligned). The
// geodesic angle's acos cannot resolve angles below ~3e-8, so it is not used here.
double PoseError(const Pose& a, const Pose& b) {
  const double dq = std::min((a.rotation.coeffs() - b.rotation.coeffs()).norm(),
                             (a.rotation.coeffs() + b.rotation.coeffs()).norm());
  return (a.translation - b.translation).norm() + dq;
}

TEST(Pose, MatrixRoundTrip) {
  std::mt19937_64 rng(1);
  for (int i = 0; i < kTrials; ++i) {
    const Pose pose = RandomPose(rng);
    const Pose back = Pose::FromMatrix(pose.ToMatrix());
    EXPECT_LT(PoseError(pose, back), 1e-12);
    const Eigen::Quaterniond q = RotationFromMatrixChecked(pose.RotationMatrix(), "test");
    EXPECT_LT(GeodesicAngle(q, pose.rotation), 1e-7);
  }
}

TEST(Pose, InverseAndComposition) {
  std::mt19937_64 rng(2);
  for (int i = 0; i < kTrials; ++i) {
    const Pose a = RandomPose(rng);
    const Pose b = RandomPose(rng);
    const Pose c = RandomPose(rng);
    EXPECT_LT(PoseError(a * a.Inverse(), Pose::Identity()), 1e-12);
    EXPECT_LT(PoseError(a.Inverse().Inverse(), a), 1e-12);
    EXPECT_LT(PoseError((a * b) * c, a * (b * c)), 1e-11);
    EXPECT_LT(PoseError((a * b).Inverse(), b.Inverse() * a.Inverse()), 1e-11);
    const Eigen::Matrix4d product = a.ToMatrix() * b.ToMatrix();
    EXPECT_LT(((a * b).ToMatrix() - product).cwiseAbs().maxCoeff(), 1e-11);
    const Eigen::Vector3d p(1.0, -2.0, 3.0);
    EXPECT_LT(((a * b) * p - a * (b * p)).norm(), 1e-11);
  }
}

TEST(Pose, GeodesicAngleIsAMetric) {
  std::mt19937_64 rng(3);
  for (int i = 0; i < kTrials; ++i) {
    const Eigen::Quaterniond a = RandomRotation(rng);
    const Eigen::Quaterniond b = RandomRotation(rng);
    const Eigen::Quaterniond c = RandomRotation(rng);
    const double ab = GeodesicAngle(a, b);
    EXPECT_GE(ab, 0.0);
    EXPECT_LE(ab, M_PI + 1e-12);
    EXPECT_DOUBLE_EQ(ab, GeodesicAngle(b, a));
    EXPECT_NEAR(GeodesicAngle(a, Eigen::Quaterniond(-b.coeffs())), ab, 1e-12);  // sign-blind
    EXPECT_LE(ab, GeodesicAngle(a, c) + GeodesicAngle(c, b) + 1e-9);
    EXPECT_LT(GeodesicAngle(a, a), 1e-7);
    // Agrees with the angle of the relative rotation matrix.
    const Eigen::Matrix3d relative = a.toRotationMatrix().transpose() * b.toRotationMatrix();
    const double from_trace = std::acos(std::clamp((relative.trace() - 1.0) / 2.0, -1.0, 1.0));
    EXPECT_NEAR(ab, from_trace, 1e-6);
  }
}

TEST(Pose, HybridDistance) {
  std::mt19937_64 rng(4);
  for (int i = 0; i < kTrials; ++i) {
    const Pose a = RandomPose(rng);
    const Pose b = RandomPose(rng);
    const Pose c = RandomPose(rng);
    const double ab = HybridDistance(a, b, 2.0, 1.5);
    EXPECT_DOUBLE_EQ(ab, HybridDistance(b, a, 2.0, 1.5));
    EXPECT_LE(ab, HybridDistance(a, c, 2.0, 1.5) + HybridDistance(c, b, 2.0, 1.5) + 1e-9);
    EXPECT_NEAR(
        ab,
        (a.translation - b.translation).norm() / 2.0 + 1.5 * GeodesicAngle(a.rotation, b.rotation),
        1e-12);
  }
}

TEST(Pose, SigmaT) {
  std::vector<Pose> poses(2);
  poses[0].translation = Eigen::Vector3d(-1, 0, 0);
  poses[1].translation = Eigen::Vector3d(1, 0, 0);
  // Variance along x is 1, along y and z 0: sigma_t = sqrt(1/3).
  EXPECT_NEAR(ComputeSigmaT(poses), std::sqrt(1.0 / 3.0), 1e-15);
  poses[1].translation = poses[0].translation;
  EXPECT_EQ(ComputeSigmaT(poses), 0.0);
  EXPECT_EQ(ComputeSigmaT({}), 0.0);
}

TEST(Pose, EulerPerturbationKeepsTheCentre) {
  std::mt19937_64 rng(5);
  for (int i = 0; i < kTrials; ++i) {
    const Pose pose = RandomPose(rng);
    const Pose same = PerturbPose(pose, Eigen::Vector3d::Zero(), 0.1, -0.2, 0.3);
    EXPECT_LT((same.translation - pose.translation).norm(), 1e-15);
    // The rotation is applied in the camera frame: R' = R Rz Ry Rx.
    const Eigen::Matrix3d expected = pose.RotationMatrix() *
                                     Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) *
                                     Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()) *
                                     Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX());
    EXPECT_LT((same.RotationMatrix() - expected).cwiseAbs().maxCoeff(), 1e-12);
    const Pose moved = PerturbPose(pose, Eigen::Vector3d(0.1, 0.2, 0.3), 0, 0, 0);
    EXPECT_LT((moved.translation - pose.translation - Eigen::Vector3d(0.1, 0.2, 0.3)).norm(),
              1e-12);
    EXPECT_LT(GeodesicAngle(moved.rotation, pose.rotation), 1e-7);
  }
  // A single angle about camera z rotates the camera's x axis towards its y axis.
  const Pose turned = PerturbPose(Pose::Identity(), Eigen::Vector3d::Zero(), 0, 0, M_PI / 2);
  EXPECT_LT((turned.rotation * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-12);
}

TEST(Pose, InputTolerances) {
  EXPECT_NO_THROW(NormalizeQuaternionChecked(Eigen::Quaterniond(1.0005, 0, 0, 0), "f:1"));
  EXPECT_THROW(NormalizeQuaternionChecked(Eigen::Quaterniond(1.01, 0, 0, 0), "f:1"), InputError);
  EXPECT_THROW(NormalizeQuaternionChecked(Eigen::Quaterniond(NAN, 0, 0, 0), "f:1"), InputError);
  Eigen::Matrix3d almost = Eigen::Matrix3d::Identity();
  almost(0, 1) = 2e-4;
  EXPECT_NO_THROW(RotationFromMatrixChecked(almost, "f:2"));
  almost(0, 1) = 0.01;
  EXPECT_THROW(RotationFromMatrixChecked(almost, "f:2"), InputError);
  Eigen::Matrix3d reflection = Eigen::Matrix3d::Identity();
  reflection(2, 2) = -1;
  EXPECT_THROW(RotationFromMatrixChecked(reflection, "f:2"), InputError);
  EXPECT_GE(CanonicalQuaternion(Eigen::Quaterniond(-0.5, 0.5, 0.5, 0.5)).w(), 0.0);
}

TEST(Camera, Scaling) {
  const Intrinsics camera{600, 600, 320, 240, 640, 480};
  const Intrinsics small = camera.ScaledToWidth(160);
  EXPECT_EQ(small.width, 160);
  EXPECT_EQ(small.height, 120);
  EXPECT_DOUBLE_EQ(small.fx, 150.0);
  EXPECT_DOUBLE_EQ(small.cy, 60.0);
  EXPECT_THROW(Intrinsics{}.Check("camera.json"), InputError);
}

}  // namespace
}  // namespace posecompass
