// Ray casting: analytic depths and points of known boxes, the first hit wins,
// agreement with the splat renderer's depth and colour, and rigid transforms.
#include "posecompass/synth/ray_cast.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "posecompass/render/renderer.h"
#include "posecompass/synth/gaussian_patches.h"
#include "posecompass/synth/rooms.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

using Eigen::Vector3d;

const Intrinsics kCamera{28.8, 28.8, 16, 12, 32, 24};

Vector3d PointAt(const RayCastImage& view, int x, int y) {
  return Vector3d(view.points_in_scene.at(x, y, 0),
                  view.points_in_scene.at(x, y, 1),
                  view.points_in_scene.at(x, y, 2));
}

// X = R (d K^-1 [u v 1]) + t: the scene coordinate a depth map implies.
Vector3d BackProject(const Pose& world_from_cam, const Intrinsics& camera, int x, int y, double d) {
  const Vector3d ray((x + 0.5 - camera.cx) / camera.fx, (y + 0.5 - camera.cy) / camera.fy, 1.0);
  return world_from_cam * (d * ray);
}

double Quantile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  return values[static_cast<size_t>(q * static_cast<double>(values.size() - 1))];
}

TEST(RayCast, FromTheCentreOfTheColourCodedRoomTheFarWallIsFourMetresAway) {
  const SyntheticScene room = ColourCodedRoom();
  const RayCastImage view = RayCastView(room, Pose::Identity(), kCamera);
  for (int y = 0; y < kCamera.height; ++y) {
    for (int x = 0; x < kCamera.width; ++x) {
      EXPECT_NEAR(view.depth.at(x, y), 4.0, 1e-6);  // the plane z = 4 fills the view
      EXPECT_EQ(view.patch[static_cast<size_t>(y) * kCamera.width + x], 5);  // the "ceiling"
      const Vector3d expected = BackProject(Pose::Identity(), kCamera, x, y, 4.0);
      EXPECT_LT((PointAt(view, x, y) - expected).norm(), 1e-5);
      const Vector3d colour = room.patches[5].texture({0, 0, expected});
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(view.rgb.at(x, y, c), colour[c], 1e-5);
    }
  }
}

TEST(RayCast, ATurnedCameraSeesTheSideWallsAtTheirAnalyticDepths) {
  const SyntheticScene room = ColourCodedRoom();
  Pose pose;  // looking along +x (camera z), 3 m from the wall x = 4
  pose.translation = Vector3d(1.0, 0.5, -1.0);
  pose.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Vector3d::UnitY()));
  const Intrinsics wide{10, 10, 16, 12, 32, 24};  // wide enough to see the floor and ceiling
  const RayCastImage view = RayCastView(room, pose, wide);
  EXPECT_NEAR(view.depth.at(16, 12), 3.0, 1e-6);
  int other_faces = 0;
  for (int y = 0; y < wide.height; ++y) {
    for (int x = 0; x < wide.width; ++x) {
      const double depth = view.depth.at(x, y);
      ASSERT_GT(depth, 0.0);
      const Vector3d p = PointAt(view, x, y);
      EXPECT_LT((p - BackProject(pose, wide, x, y, depth)).norm(), 1e-5);
      // On the boundary of the box: one coordinate at its bound, the rest inside.
      const Vector3d half(4, 3, 4);
      const double outside = (p.cwiseAbs() - half).maxCoeff();
      EXPECT_NEAR(outside, 0.0, 1e-5);
      other_faces += view.patch[static_cast<size_t>(y) * wide.width + x] != 2;
    }
  }
  EXPECT_GT(other_faces, 0);  // the wide view reaches past the x = 4 wall
}

TEST(RayCast, AnObjectHidesTheFloorBehindIt) {
  SyntheticScene scene;
  AddPatch(
      {-5, -5, 0}, Vector3d::UnitX(), Vector3d::UnitY(), 10, 10, UniformTexture({0, 1, 0}), &scene);
  AddBox({-0.5, -0.5, 0}, {1, 1, 1}, UniformTexture({1, 0, 0}), &scene);
  Pose down;  // 3 m above the floor looking straight down (camera z = world -z)
  down.translation = Vector3d(0, 0, 3);
  down.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Vector3d::UnitX()));
  const RayCastImage view = RayCastView(scene, down, kCamera);
  EXPECT_NEAR(view.depth.at(16, 12), 2.0, 1e-6);  // the lid at z = 1
  EXPECT_EQ(view.patch[12 * 32 + 16], 5);
  EXPECT_FLOAT_EQ(view.rgb.at(16, 12, 0), 1.0f);
  EXPECT_NEAR(view.depth.at(0, 0), 3.0, 1e-6);  // the corner sees the floor
  EXPECT_FLOAT_EQ(view.rgb.at(0, 0, 1), 1.0f);
  EXPECT_EQ(view.patch[0], 0);
}

TEST(RayCast, MissesAndTheNearestOfTwoPatches) {
  SyntheticScene scene;
  AddPatch(
      {-1, -1, 3}, Vector3d::UnitX(), Vector3d::UnitY(), 2, 2, UniformTexture({0, 0, 1}), &scene);
  AddPatch(
      {-1, -1, 2}, Vector3d::UnitX(), Vector3d::UnitY(), 2, 2, UniformTexture({1, 0, 0}), &scene);
  const RayHit hit = CastRay(scene, Vector3d::Zero(), Vector3d::UnitZ());
  ASSERT_TRUE(hit.hit());
  EXPECT_EQ(hit.patch, 1);  // nearer, though listed second
  EXPECT_DOUBLE_EQ(hit.distance, 2.0);
  EXPECT_EQ(hit.colour, Vector3d(1, 0, 0));
  EXPECT_FALSE(CastRay(scene, Vector3d::Zero(), -Vector3d::UnitZ()).hit());
  EXPECT_FALSE(CastRay(scene, Vector3d::Zero(), Vector3d::UnitX()).hit());   // parallel
  EXPECT_FALSE(CastRay(scene, Vector3d(5, 0, 0), Vector3d::UnitZ()).hit());  // beside the patches
  RayCastOptions grey;
  grey.background = Vector3d(0.5, 0.5, 0.5);
  Pose away;
  away.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Vector3d::UnitY()));
  const RayCastImage view = RayCastView(scene, away, kCamera, grey);
  EXPECT_EQ(view.depth.at(3, 4), 0.0f);
  EXPECT_EQ(view.patch[40], -1);
  EXPECT_EQ(view.rgb.at(3, 4, 2), 0.5f);
  grey.samples_per_side = 0;
  EXPECT_THROW(RayCastView(scene, away, kCamera, grey), InputError);
}

TEST(RayCast, SupersamplingAveragesTheSubpixelRays) {
  const SyntheticScene room = ColourCodedRoom();
  Pose pose;
  pose.translation = Vector3d(0.3, -0.2, 0.5);
  pose.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.6, Vector3d(0.2, 1, 0.1).normalized()));
  RayCastOptions options;
  options.samples_per_side = 3;
  const RayCastImage view = RayCastView(room, pose, kCamera, options);
  const RayCastImage plain = RayCastView(room, pose, kCamera);
  EXPECT_EQ(view.depth.data, plain.depth.data);  // geometry from the centre ray either way
  const Eigen::Matrix3d rotation = pose.RotationMatrix();
  for (const auto& [x, y] : {std::pair{0, 0}, std::pair{13, 7}, std::pair{31, 23}}) {
    Vector3d sum = Vector3d::Zero();
    for (int sy = 0; sy < 3; ++sy) {
      for (int sx = 0; sx < 3; ++sx) {
        const Vector3d ray(((x + (sx + 0.5) / 3) - kCamera.cx) / kCamera.fx,
                           ((y + (sy + 0.5) / 3) - kCamera.cy) / kCamera.fy,
                           1.0);
        sum += CastRay(room, pose.translation, rotation * ray.normalized()).colour;
      }
    }
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(view.rgb.at(x, y, c), sum[c] / 9, 1e-6);
  }
}

TEST(RayCast, AgreesWithTheSplatsDepthAndColourRender) {
  // A 3 x 3 x 2.5 m room of plain and noise-textured walls with a box in it.
  SyntheticScene scene;
  AddRoomShell(Box3d{{-1.5, -1.5, 0}, {1.5, 1.5, 2.5}},
               {UniformTexture({0.8f, 0.6f, 0.4f}),
                NoiseTexture({0.5f, 0.7f, 0.9f}, 0.3, 1),
                UniformTexture({0.3f, 0.7f, 0.4f}),
                NoiseTexture({0.9f, 0.5f, 0.5f}, 0.3, 2),
                UniformTexture({0.5f, 0.5f, 0.5f}),
                UniformTexture({0.9f, 0.9f, 0.9f})},
               &scene);
  AddBox({0.3, 0.2, 0}, {0.4, 0.5, 0.9}, UniformTexture({0.2f, 0.2f, 0.8f}), &scene);
  SplatOptions splat;
  splat.spacing = 0.02;
  const PreparedScene prepared(MakeGaussians(scene, splat));
  const Intrinsics camera{48, 48, 32, 24, 64, 48};
  Renderer renderer;
  std::vector<double> depth_errors;
  std::vector<double> colour_errors;
  for (int view = 0; view < 4; ++view) {
    Pose pose;  // at 1.2 m height looking around the room, slightly down
    pose.translation = Vector3d(-0.3 + 0.2 * view, -0.2, 1.2);
    const Eigen::Matrix3d upright =
        Eigen::AngleAxisd(-M_PI / 2, Vector3d::UnitX()).toRotationMatrix();
    pose.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(view * M_PI / 2, Vector3d::UnitZ()) *
                                       upright * Eigen::AngleAxisd(-0.2, Vector3d::UnitX()));
    const RayCastImage exact = RayCastView(scene, pose, camera);
    const RenderResult render = renderer.Render(prepared, pose, camera);
    for (int y = 0; y < camera.height; ++y) {
      for (int x = 0; x < camera.width; ++x) {
        ASSERT_GT(exact.depth.at(x, y), 0.0f);  // a closed room
        EXPECT_GT(render.alpha.at(x, y), 0.99f);
        depth_errors.push_back(std::abs(render.depth.at(x, y) - exact.depth.at(x, y)));
        for (int c = 0; c < 3; ++c) {
          colour_errors.push_back(std::abs(render.rgb.at(x, y, c) - exact.rgb.at(x, y, c)));
        }
      }
    }
  }
  // Within a centimetre almost everywhere (the splat's depth is a blend of
  // Gaussian centres, a few millimetres nearer on oblique walls); the misses
  // are edges, corners and the noise texture's detail below the spacing.
  EXPECT_LT(Quantile(depth_errors, 0.5), 0.008);
  EXPECT_LT(Quantile(depth_errors, 0.9), 0.012);
  EXPECT_LT(Quantile(colour_errors, 0.5), 0.005);
  EXPECT_LT(Quantile(colour_errors, 0.9), 0.05);
}

TEST(RayCast, ATransformedSceneLooksTheSameFromTheTransformedPose) {
  const SyntheticScene room = ColourCodedRoom();
  Pose new_from_old;
  new_from_old.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(2.1, Vector3d(1, -2, 0.5).normalized()));
  new_from_old.translation = Vector3d(10, -3, 7);
  const SyntheticScene moved = Transformed(room, new_from_old);
  Pose pose;
  pose.translation = Vector3d(0.5, 0.4, -1.2);
  pose.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(-0.8, Vector3d(0.3, 1, 0).normalized()));
  const RayCastImage a = RayCastView(room, pose, kCamera);
  const RayCastImage b = RayCastView(moved, new_from_old * pose, kCamera);
  int same_patch = 0;
  for (int y = 0; y < kCamera.height; ++y) {
    for (int x = 0; x < kCamera.width; ++x) {
      EXPECT_NEAR(a.depth.at(x, y), b.depth.at(x, y), 1e-5);
      EXPECT_LT((new_from_old * PointAt(a, x, y) - PointAt(b, x, y)).norm(), 1e-4);
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(a.rgb.at(x, y, c), b.rgb.at(x, y, c), 1e-5);
      const size_t i = static_cast<size_t>(y) * kCamera.width + x;
      same_patch += a.patch[i] == b.patch[i];
    }
  }
  EXPECT_GE(same_patch, kCamera.width * kCamera.height - 2);  // up to rounding at an edge
  const Box3d back = Bounds(Transformed(moved, new_from_old.Inverse()));
  EXPECT_LT((back.min - Vector3d(-4, -3, -4)).norm(), 1e-12);
  EXPECT_LT((back.max - Vector3d(4, 3, 4)).norm(), 1e-12);
}

}  // namespace
}  // namespace posecompass
