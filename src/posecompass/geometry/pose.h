// Rigid camera poses: world_from_cam with OpenCV camera axes (x right, y down,
// z forward), and the pose-space distances of DESIGN §5.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string_view>
#include <vector>

namespace posecompass {

// A rigid transform a_from_b. Used for camera poses as world_from_cam: `rotation`
// turns camera-frame directions into world-frame ones and `translation` is the
// camera centre in world coordinates (metres).
struct Pose {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  // unit, w x y z
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  static Pose Identity() { return Pose{}; }
  // The 3x3 rotation matrix.
  Eigen::Matrix3d RotationMatrix() const { return rotation.toRotationMatrix(); }
  // The homogeneous 4x4 matrix [R t; 0 1].
  Eigen::Matrix4d ToMatrix() const;
  // From a 4x4 matrix whose top-left block is a rotation (not checked; see
  // RotationFromMatrixChecked for input that needs checking).
  static Pose FromMatrix(const Eigen::Matrix4d& a_from_b);
  // b_from_a for a pose a_from_b.
  Pose Inverse() const;
  // Composition: (a_from_b * b_from_c) = a_from_c.
  Pose operator*(const Pose& b_from_c) const;
  // Maps a point p_in_b to p_in_a.
  Eigen::Vector3d operator*(const Eigen::Vector3d& p_in_b) const;
};

// Geodesic angle between two rotations, radians in [0, pi]: 2 acos(|<a, b>|),
// the dot product clamped to 1. Insensitive to the quaternion sign.
double GeodesicAngle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

// Hybrid pose distance of DESIGN §5:
// ||t_a - t_b|| / sigma_t + lambda * GeodesicAngle(R_a, R_b).
double HybridDistance(const Pose& a, const Pose& b, double sigma_t, double lambda);

// sigma_t = sqrt(1/(3N) sum_i ||t_i - mean(t)||^2) over the pose centres: the RMS
// per-axis standard deviation. Returns 0 for fewer than two distinct centres.
double ComputeSigmaT(const std::vector<Pose>& poses);

// Rz(c) * Ry(b) * Rx(a), right-handed, angles in radians.
Eigen::Matrix3d EulerZyxRotation(double a, double b, double c);

// The candidate perturbation of DESIGN §4: the centre moves by `offset_in_world`
// and the rotation turns in the camera frame about the camera centre:
// R' = R * Rz(c) Ry(b) Rx(a).
Pose PerturbPose(const Pose& world_from_cam,
                 const Eigen::Vector3d& offset_in_world,
                 double a,
                 double b,
                 double c);

// The same quaternion with w >= 0 (how quaternions are written).
Eigen::Quaterniond CanonicalQuaternion(const Eigen::Quaterniond& q);

// Input tolerance of DESIGN §3 for quaternion norms and |R^T R - I|.
inline constexpr double kRotationTolerance = 1e-3;

// Normalises an input quaternion; throws InputError naming `where` if it holds
// NaN/Inf or its norm is off 1 by more than kRotationTolerance.
Eigen::Quaterniond NormalizeQuaternionChecked(const Eigen::Quaterniond& q, std::string_view where);

// Turns an input rotation matrix into a unit quaternion; throws InputError naming
// `where` if it holds NaN/Inf, max|R^T R - I| > kRotationTolerance, or det(R) < 0.
Eigen::Quaterniond RotationFromMatrixChecked(const Eigen::Matrix3d& rotation,
                                             std::string_view where);

}  // namespace posecompass
