#include "posecompass/synth/ray_cast.h"

#include <limits>

#include "posecompass/util/error.h"

namespace posecompass {

using Eigen::Vector3d;

namespace {

constexpr double kEdgeSlack = 1e-9;  // metres: hits this far outside an edge still count

struct Ray {
  Vector3d origin;
  Vector3d direction;           // world frame, unit
  double z_per_distance = 1.0;  // view-space z per metre along the ray
};

// The ray through pixel position (u, v), camera frame turned into the world.
Ray PixelRay(const Pose& world_from_cam,
             const Eigen::Matrix3d& rotation,
             const Intrinsics& camera,
             double u,
             double v) {
  const Vector3d ray_in_cam =
      Vector3d((u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0).normalized();
  return Ray{world_from_cam.translation, rotation * ray_in_cam, ray_in_cam.z()};
}

}  // namespace

RayHit CastRay(const SyntheticScene& scene, const Vector3d& origin, const Vector3d& direction) {
  RayHit hit;
  double best = std::numeric_limits<double>::infinity();
  double hit_u = 0.0;
  double hit_v = 0.0;
  for (size_t i = 0; i < scene.patches.size(); ++i) {
    const TexturedPatch& patch = scene.patches[i];
    const Vector3d normal = patch.Normal();
    const double facing = normal.dot(direction);
    if (facing == 0.0) continue;
    // For an axis-aligned patch both dot products are exact: s is
    // (plane - origin[axis]) / direction[axis].
    const double s = normal.dot(patch.origin - origin) / facing;
    if (!(s > 0 && s < best)) continue;
    const Vector3d p = origin + s * direction;
    const Vector3d offset = p - patch.origin;
    const double u = offset.dot(patch.u_axis);
    const double v = offset.dot(patch.v_axis);
    if (u < -kEdgeSlack || v < -kEdgeSlack || u > patch.width + kEdgeSlack ||
        v > patch.height + kEdgeSlack) {
      continue;
    }
    best = s;
    hit.patch = static_cast<int>(i);
    hit.distance = s;
    hit.p_in_scene = p;
    hit_u = u;
    hit_v = v;
  }
  if (hit.hit()) {
    hit.colour = scene.patches[static_cast<size_t>(hit.patch)].texture(
        SurfacePoint{hit_u, hit_v, hit.p_in_scene});
  }
  return hit;
}

void RayCastOptions::Check() const {
  PC_CHECK_INPUT(samples_per_side >= 1 && samples_per_side <= 16,
                 "ray cast: samples_per_side in [1, 16], not {}",
                 samples_per_side);
}

RayCastImage RayCastView(const SyntheticScene& scene,
                         const Pose& world_from_cam,
                         const Intrinsics& camera,
                         const RayCastOptions& options) {
  options.Check();
  camera.Check("ray cast camera");
  const int n = options.samples_per_side;
  const double samples = static_cast<double>(n) * n;
  const Eigen::Matrix3d rotation = world_from_cam.RotationMatrix();
  RayCastImage out;
  out.rgb = Image(camera.width, camera.height, 3);
  out.depth = Image(camera.width, camera.height, 1);
  out.points_in_scene = Image(camera.width, camera.height, 3);
  out.patch.assign(out.rgb.pixels(), -1);
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      const Ray centre = PixelRay(world_from_cam, rotation, camera, x + 0.5, y + 0.5);
      const RayHit hit = CastRay(scene, centre.origin, centre.direction);
      Vector3d sum = Vector3d::Zero();
      if (n == 1) {
        sum = hit.hit() ? hit.colour : options.background;
      } else {
        for (int sy = 0; sy < n; ++sy) {
          for (int sx = 0; sx < n; ++sx) {
            const Ray ray =
                PixelRay(world_from_cam, rotation, camera, x + (sx + 0.5) / n, y + (sy + 0.5) / n);
            const RayHit sample = CastRay(scene, ray.origin, ray.direction);
            sum += sample.hit() ? sample.colour : options.background;
          }
        }
      }
      for (int c = 0; c < 3; ++c) out.rgb.at(x, y, c) = static_cast<float>(sum[c] / samples);
      if (!hit.hit()) continue;
      out.depth.at(x, y) = static_cast<float>(hit.distance * centre.z_per_distance);
      for (int c = 0; c < 3; ++c) {
        out.points_in_scene.at(x, y, c) = static_cast<float>(hit.p_in_scene[c]);
      }
      out.patch[static_cast<size_t>(y) * camera.width + x] = hit.patch;
    }
  }
  return out;
}

}  // namespace posecompass
