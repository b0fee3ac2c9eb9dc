#include "posecompass/pnp/pnp.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

// Correspondences as OpenCV takes them; doubles, so that LM keeps full precision
// (solvePnPRansac itself samples and scores in float).
struct Correspondences {
  std::vector<cv::Point3d> world;  // [N], metres, world frame
  std::vector<cv::Point2d> pixel;  // [N], pixels
};

// p_in_cam = rotation * p_in_world + translation.
struct CamFromWorld {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();  // metres
};

constexpr int kRefineRounds = 2;
constexpr int kMaxLmIterations = 50;
constexpr int64_t kMaxGridPixels = 1 << 20;  // a side of the image the grid covers

cv::Matx33d CameraMatrix(const Intrinsics& camera) {
  return {camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0};
}

CamFromWorld FromOpenCv(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Matx33d rotation;
  cv::Rodrigues(rvec, rotation);
  CamFromWorld pose;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) pose.rotation(r, c) = rotation(r, c);
    pose.translation(r) = tvec.at<double>(r);
  }
  return pose;
}

Eigen::Vector3d ToEigen(const cv::Point3d& p) { return {p.x, p.y, p.z}; }

// Indices of the correspondences with positive depth and reprojection error
// <= threshold under `pose`.
std::vector<int> FindInliers(const Correspondences& data,
                             const CamFromWorld& pose,
                             const Intrinsics& camera,
                             double threshold_px) {
  const double threshold_squared = threshold_px * threshold_px;
  std::vector<int> inliers;
  for (size_t i = 0; i < data.world.size(); ++i) {
    const Eigen::Vector3d p_in_cam = pose.rotation * ToEigen(data.world[i]) + pose.translation;
    if (!(p_in_cam.z() > 0.0)) continue;
    const double du = camera.fx * p_in_cam.x() / p_in_cam.z() + camera.cx - data.pixel[i].x;
    const double dv = camera.fy * p_in_cam.y() / p_in_cam.z() + camera.cy - data.pixel[i].y;
    if (du * du + dv * dv <= threshold_squared) inliers.push_back(static_cast<int>(i));
  }
  return inliers;
}

// Sum of squared reprojection errors (pixels^2) of the `inliers`; infinite when
// one of them is not in front of the camera.
double ReprojectionCost(const Correspondences& data,
                        const std::vector<int>& inliers,
                        const CamFromWorld& pose,
                        const Intrinsics& camera) {
  double cost = 0.0;
  for (const int i : inliers) {
    const Eigen::Vector3d p_in_cam = pose.rotation * ToEigen(data.world[i]) + pose.translation;
    if (!(p_in_cam.z() > 0.0)) return std::numeric_limits<double>::infinity();
    const double du = camera.fx * p_in_cam.x() / p_in_cam.z() + camera.cx - data.pixel[i].x;
    const double dv = camera.fy * p_in_cam.y() / p_in_cam.z() + camera.cy - data.pixel[i].y;
    cost += du * du + dv * dv;
  }
  return cost;
}

// pose moved by delta = (w, dt) on the left: p_in_cam' = exp(w) p_in_cam + dt.
CamFromWorld Perturbed(const CamFromWorld& pose, const Eigen::Matrix<double, 6, 1>& delta) {
  const Eigen::Vector3d w = delta.head<3>();
  const double angle = w.norm();
  const Eigen::Matrix3d turn = angle > 0.0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix()
                                           : Eigen::Matrix3d::Identity();
  return {turn * pose.rotation, turn * pose.translation + delta.tail<3>()};
}

// Levenberg-Marquardt on the reprojection error of the `inliers`, from `pose`.
// Written here rather than cv::solvePnPRefineLM, which in OpenCV 4.6 spends
// ~13 ms on allocations for 3,000 points, and whose default stop (FLT_EPSILON)
// leaves exact data at ~1e-8 instead of double precision.
void RefineOnInliers(const Correspondences& data,
                     const std::vector<int>& inliers,
                     const Intrinsics& camera,
                     CamFromWorld& pose) {
  double cost = ReprojectionCost(data, inliers, pose, camera);
  double damping = 1e-4;
  for (int iteration = 0; iteration < kMaxLmIterations && cost > 0.0; ++iteration) {
    Eigen::Matrix<double, 6, 6> jtj = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> jtr = Eigen::Matrix<double, 6, 1>::Zero();
    for (const int i : inliers) {
      const Eigen::Vector3d p = pose.rotation * ToEigen(data.world[i]) + pose.translation;
      const double inv_z = 1.0 / p.z();
      const Eigen::Vector2d residual(camera.fx * p.x() * inv_z + camera.cx - data.pixel[i].x,
                                     camera.fy * p.y() * inv_z + camera.cy - data.pixel[i].y);
      Eigen::Matrix<double, 2, 3> d_pixel_d_p;  // [2, 3]
      d_pixel_d_p << camera.fx * inv_z, 0.0, -camera.fx * p.x() * inv_z * inv_z, 0.0,
          camera.fy * inv_z, -camera.fy * p.y() * inv_z * inv_z;
      Eigen::Matrix<double, 3, 6> d_p_d_delta;  // [3, 6]: (-[p]x, I)
      d_p_d_delta << 0.0, p.z(), -p.y(), 1.0, 0.0, 0.0, -p.z(), 0.0, p.x(), 0.0, 1.0, 0.0, p.y(),
          -p.x(), 0.0, 0.0, 0.0, 1.0;
      const Eigen::Matrix<double, 2, 6> jacobian = d_pixel_d_p * d_p_d_delta;
      jtj.noalias() += jacobian.transpose() * jacobian;
      jtr.noalias() += jacobian.transpose() * residual;
    }
    Eigen::Matrix<double, 6, 6> damped = jtj;
    damped.diagonal() *= 1.0 + damping;
    const Eigen::Matrix<double, 6, 1> delta = damped.ldlt().solve(-jtr);
    if (!delta.allFinite()) return;
    const CamFromWorld candidate = Perturbed(pose, delta);
    const double candidate_cost = ReprojectionCost(data, inliers, candidate, camera);
    if (candidate_cost < cost) {
      pose = candidate;
      cost = candidate_cost;
      damping = std::max(damping / 10.0, 1e-12);
    } else {
      damping *= 10.0;
      if (damping > 1e8) return;
    }
    if (delta.norm() < 1e-12) return;  // radians and metres: converged
  }
}

Pose WorldFromCam(const CamFromWorld& pose) {
  Pose world_from_cam;
  world_from_cam.rotation =
      CanonicalQuaternion(Eigen::Quaterniond(pose.rotation.transpose()).normalized());
  world_from_cam.translation = -(pose.rotation.transpose() * pose.translation);
  return world_from_cam;
}

// RANSAC (AP3P hypotheses, EPnP on the winner's inliers), then LM rounds.
// False when OpenCV finds no pose or reports degenerate geometry.
bool EstimatePose(const Correspondences& data,
                  const Intrinsics& camera,
                  const PnpOptions& options,
                  CamFromWorld& pose) {
  try {
    std::vector<int> ransac_inliers;
    cv::Mat rvec;
    cv::Mat tvec;
    if (!cv::solvePnPRansac(data.world,
                            data.pixel,
                            CameraMatrix(camera),
                            cv::noArray(),
                            rvec,
                            tvec,
                            false,
                            options.iterations,
                            static_cast<float>(options.inlier_threshold_px),
                            options.confidence,
                            ransac_inliers,
                            cv::SOLVEPNP_AP3P)) {
      return false;
    }
    if (!cv::checkRange(rvec) || !cv::checkRange(tvec)) return false;
    pose = FromOpenCv(rvec, tvec);
    for (int round = 0; options.refine && round < kRefineRounds; ++round) {
      const std::vector<int> inliers = FindInliers(data, pose, camera, options.inlier_threshold_px);
      if (static_cast<int>(inliers.size()) < options.min_inliers) break;
      RefineOnInliers(data, inliers, camera, pose);
    }
  } catch (const cv::Exception&) {
    return false;  // OpenCV's asserts on degenerate configurations: no pose
  }
  return pose.rotation.allFinite() && pose.translation.allFinite();
}

}  // namespace

void PnpOptions::Check() const {
  PC_CHECK_INPUT(iterations >= 1, "PnpOptions.iterations {} must be at least 1", iterations);
  PC_CHECK_INPUT(std::isfinite(inlier_threshold_px) && inlier_threshold_px > 0,
                 "PnpOptions.inlier_threshold_px {} must be positive and finite",
                 inlier_threshold_px);
  PC_CHECK_INPUT(
      confidence > 0 && confidence < 1, "PnpOptions.confidence {} must be in (0, 1)", confidence);
  PC_CHECK_INPUT(min_inliers >= 4,
                 "PnpOptions.min_inliers {} must be at least 4 (a PnP minimal set)",
                 min_inliers);
}

PnpResult SolvePnpRansac(const std::vector<Eigen::Vector3d>& world_points,
                         const std::vector<Eigen::Vector2d>& pixels,
                         const Intrinsics& camera,
                         const PnpOptions& options) {
  options.Check();
  camera.Check("SolvePnpRansac camera");
  PC_CHECK_INPUT(world_points.size() == pixels.size(),
                 "SolvePnpRansac: {} world points but {} pixels",
                 world_points.size(),
                 pixels.size());
  Correspondences data;
  for (size_t i = 0; i < world_points.size(); ++i) {
    if (!world_points[i].allFinite() || !pixels[i].allFinite()) continue;
    data.world.emplace_back(world_points[i].x(), world_points[i].y(), world_points[i].z());
    data.pixel.emplace_back(pixels[i].x(), pixels[i].y());
  }
  PnpResult result;
  result.correspondences = static_cast<int>(data.world.size());
  if (result.correspondences < options.min_inliers) return result;

  CamFromWorld pose;
  if (!EstimatePose(data, camera, options, pose)) return result;
  const int inliers =
      static_cast<int>(FindInliers(data, pose, camera, options.inlier_threshold_px).size());
  if (inliers < options.min_inliers) return result;
  result.found = true;
  result.world_from_cam = WorldFromCam(pose);
  result.inliers = inliers;
  return result;
}

PnpResult SolvePnpFromCells(const std::vector<Eigen::Vector3f>& points,
                            const std::vector<uint8_t>& valid,
                            int cols,
                            int rows,
                            const Intrinsics& camera,
                            int cell,
                            const PnpOptions& options) {
  PC_CHECK_INPUT(cols >= 1 && rows >= 1 && cell >= 1,
                 "SolvePnpFromCells: grid {}x{} of {}-pixel cells must be at least 1x1 of 1",
                 cols,
                 rows,
                 cell);
  PC_CHECK_INPUT(int64_t{cols} * cell <= kMaxGridPixels && int64_t{rows} * cell <= kMaxGridPixels,
                 "SolvePnpFromCells: grid {}x{} of {}-pixel cells is beyond {} pixels a side",
                 cols,
                 rows,
                 cell,
                 kMaxGridPixels);
  const size_t cells = static_cast<size_t>(cols) * static_cast<size_t>(rows);
  PC_CHECK_INPUT(points.size() == cells && valid.size() == cells,
                 "SolvePnpFromCells: a {}x{} grid needs {} points and flags, got {} and {}",
                 cols,
                 rows,
                 cells,
                 points.size(),
                 valid.size());
  camera.Check("SolvePnpFromCells camera");
  const Intrinsics grid_camera = camera.Resized(cols * cell, rows * cell);
  std::vector<Eigen::Vector3d> world_points;
  std::vector<Eigen::Vector2d> pixels;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const size_t index = static_cast<size_t>(r) * cols + c;
      if (valid[index] == 0) continue;
      world_points.push_back(points[index].cast<double>());
      pixels.emplace_back(cell * (c + 0.5), cell * (r + 0.5));
    }
  }
  return SolvePnpRansac(world_points, pixels, grid_camera, options);
}

double PoseSupport(const std::vector<Eigen::Vector3f>& points,
                   const std::vector<uint8_t>& valid,
                   int cols,
                   int rows,
                   const Intrinsics& camera,
                   const Pose& world_from_cam,
                   int cell,
                   double scale) {
  const size_t cells = static_cast<size_t>(cols) * static_cast<size_t>(rows);
  PC_CHECK_INPUT(
      cols >= 1 && rows >= 1 && cell >= 1 && points.size() == cells && valid.size() == cells,
      "pose support: {} points and {} flags for {} x {} cells of {} px",
      points.size(),
      valid.size(),
      cols,
      rows,
      cell);
  PC_CHECK_INPUT(
      std::isfinite(scale) && scale > 0, "pose support: scale must be > 0, not {}", scale);
  const Intrinsics grid = camera.Resized(cols * cell, rows * cell);
  const Eigen::Matrix3d rotation = world_from_cam.RotationMatrix();
  double support = 0.0;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const size_t i = static_cast<size_t>(r) * cols + c;
      if (valid[i] == 0) continue;
      const Eigen::Vector3d offset = points[i].cast<double>() - world_from_cam.translation;
      const double distance = offset.norm();
      if (!(distance > 0) || !std::isfinite(distance)) continue;
      const Eigen::Vector3d ray(
          (cell * (c + 0.5) - grid.cx) / grid.fx, (cell * (r + 0.5) - grid.cy) / grid.fy, 1.0);
      const double cosine = (rotation * ray.normalized()).dot(offset) / distance;
      support += scale / (scale + 2.0 * (1.0 - cosine));
    }
  }
  return support;
}

size_t MostSupportedPose(const std::vector<Eigen::Vector3f>& points,
                         const std::vector<uint8_t>& valid,
                         int cols,
                         int rows,
                         const Intrinsics& camera,
                         const std::vector<Pose>& poses,
                         int cell) {
  PC_CHECK_INPUT(!poses.empty(), "pose support: no poses to choose from");
  size_t best = 0;
  double best_support = -1.0;
  for (size_t k = 0; k < poses.size(); ++k) {
    const double support = PoseSupport(points, valid, cols, rows, camera, poses[k], cell);
    if (support > best_support) {
      best = k;
      best_support = support;
    }
  }
  return best;
}

}  // namespace posecompass
