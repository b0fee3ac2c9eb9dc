#include "posecompass/geometry/similarity.h"

#include <gtest/gtest.h>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

TEST(Similarity, MatrixRoundTripAndPoses) {
  Similarity similarity;
  similarity.scale = 2.5;
  similarity.rotation_translation.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  similarity.rotation_translation.translation = Eigen::Vector3d(1, -2, 0.5);
  const Similarity back = Similarity::FromMatrix(similarity.ToMatrix(), "test");
  EXPECT_NEAR(back.scale, 2.5, 1e-12);
  EXPECT_LT((back.ToMatrix() - similarity.ToMatrix()).cwiseAbs().maxCoeff(), 1e-12);
  // A point seen by a camera maps consistently: transform the camera, then look.
  Pose world_from_cam;
  world_from_cam.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitY()));
  world_from_cam.translation = Eigen::Vector3d(0.5, 0.1, -2);
  const Eigen::Vector3d p_in_world(1, 2, 3);
  const Pose splat_from_cam = similarity.TransformPose(world_from_cam);
  const Eigen::Vector3d direction_world = (world_from_cam.Inverse() * p_in_world).normalized();
  const Eigen::Vector3d direction_splat =
      (splat_from_cam.Inverse() * (similarity * p_in_world)).normalized();
  EXPECT_LT((direction_world - direction_splat).norm(), 1e-12);
  EXPECT_FALSE(similarity.IsIdentity());
  EXPECT_TRUE(Similarity{}.IsIdentity());
}

TEST(Similarity, RejectsNonSimilarities) {
  Eigen::Matrix4d shear = Eigen::Matrix4d::Identity();
  shear(0, 1) = 0.5;
  EXPECT_THROW(Similarity::FromMatrix(shear, "m"), InputError);
  Eigen::Matrix4d mirror = Eigen::Matrix4d::Identity();
  mirror(0, 0) = -1;
  EXPECT_THROW(Similarity::FromMatrix(mirror, "m"), InputError);
  Eigen::Matrix4d projective = Eigen::Matrix4d::Identity();
  projective(3, 0) = 1;
  EXPECT_THROW(Similarity::FromMatrix(projective, "m"), InputError);
}

}  // namespace
}  // namespace posecompass
