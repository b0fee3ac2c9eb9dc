// A similarity transform b_from_a: p_in_b = scale * R * p_in_a + t. Used as
// splat_from_world to place dataset poses in a splat's own frame and scale
// (DESIGN §3 "Scene alignment").
#pragma once

#include <Eigen/Core>
#include <string_view>

#include "posecompass/geometry/pose.h"

namespace posecompass {

struct Similarity {
  double scale = 1.0;         // b units per a unit
  Pose rotation_translation;  // R and t

  // From a 4x4 matrix [sR t; 0 1]; throws InputError naming `where` unless the
  // top-left block is a positive scale times a rotation (DESIGN §3 tolerance)
  // and the last row is 0 0 0 1.
  static Similarity FromMatrix(const Eigen::Matrix4d& matrix, std::string_view where);
  Eigen::Matrix4d ToMatrix() const;

  bool IsIdentity() const;
  // Maps a point p_in_a to p_in_b.
  Eigen::Vector3d operator*(const Eigen::Vector3d& p_in_a) const;
  // Maps a camera pose a_from_cam to b_from_cam (the camera's axes turn with R;
  // its centre maps as a point; the camera keeps unit scale).
  Pose TransformPose(const Pose& a_from_cam) const;
};

}  // namespace posecompass
