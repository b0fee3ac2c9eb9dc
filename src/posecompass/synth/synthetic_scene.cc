#include "posecompass/synth/synthetic_scene.h"

#include <algorithm>

namespace posecompass {

using Eigen::Vector3d;

void AddPatch(const Vector3d& origin,
              const Vector3d& u_axis,
              const Vector3d& v_axis,
              double width,
              double height,
              const Texture& texture,
              SyntheticScene* scene) {
  scene->patches.push_back(TexturedPatch{origin, u_axis, v_axis, width, height, texture});
}

void AddBox(const Vector3d& corner,
            const Vector3d& size,
            const Texture& texture,
            SyntheticScene* scene) {
  const Vector3d x = Vector3d::UnitX();
  const Vector3d y = Vector3d::UnitY();
  const Vector3d z = Vector3d::UnitZ();
  AddPatch(corner, x, z, size.x(), size.z(), texture, scene);
  AddPatch(corner + Vector3d(0, size.y(), 0), x, z, size.x(), size.z(), texture, scene);
  AddPatch(corner, y, z, size.y(), size.z(), texture, scene);
  AddPatch(corner + Vector3d(size.x(), 0, 0), y, z, size.y(), size.z(), texture, scene);
  AddPatch(corner + Vector3d(0, 0, size.z()), x, y, size.x(), size.y(), texture, scene);
}

void AddRoomShell(const Box3d& bounds,
                  const std::array<Texture, 6>& textures,
                  SyntheticScene* scene) {
  const Vector3d x = Vector3d::UnitX();
  const Vector3d y = Vector3d::UnitY();
  const Vector3d z = Vector3d::UnitZ();
  const Vector3d& lo = bounds.min;
  const Vector3d& hi = bounds.max;
  const double size_x = hi.x() - lo.x();
  const double size_y = hi.y() - lo.y();
  const double size_z = hi.z() - lo.z();
  AddPatch({lo.x(), hi.y(), lo.z()}, x, z, size_x, size_z, textures[0], scene);
  AddPatch(lo, x, z, size_x, size_z, textures[1], scene);
  AddPatch({hi.x(), lo.y(), lo.z()}, y, z, size_y, size_z, textures[2], scene);
  AddPatch(lo, y, z, size_y, size_z, textures[3], scene);
  AddPatch(lo, x, y, size_x, size_y, textures[4], scene);
  AddPatch({lo.x(), lo.y(), hi.z()}, x, y, size_x, size_y, textures[5], scene);
}

Box3d Bounds(const SyntheticScene& scene) {
  if (scene.patches.empty()) return Box3d{};
  Box3d box{scene.patches[0].origin, scene.patches[0].origin};
  for (const TexturedPatch& patch : scene.patches) {
    for (const double a : {0.0, patch.width}) {
      for (const double b : {0.0, patch.height}) {
        const Vector3d corner = patch.origin + a * patch.u_axis + b * patch.v_axis;
        box.min = box.min.cwiseMin(corner);
        box.max = box.max.cwiseMax(corner);
      }
    }
  }
  return box;
}

SyntheticScene Transformed(const SyntheticScene& scene, const Pose& new_from_old) {
  const Pose old_from_new = new_from_old.Inverse();
  const Eigen::Matrix3d rotation = new_from_old.RotationMatrix();
  SyntheticScene moved;
  for (const TexturedPatch& patch : scene.patches) {
    TexturedPatch out = patch;
    out.origin = new_from_old * patch.origin;
    out.u_axis = rotation * patch.u_axis;
    out.v_axis = rotation * patch.v_axis;
    out.texture = [texture = patch.texture, old_from_new](const SurfacePoint& point) {
      return texture(SurfacePoint{point.u, point.v, old_from_new * point.p_in_scene});
    };
    moved.patches.push_back(std::move(out));
  }
  return moved;
}

}  // namespace posecompass
