// RANSAC-PnP: the camera pose that 2D-3D correspondences imply, used as the
// geometric reference of a scene-coordinate map (the map's own ceiling beside
// the learned pose head). The only module that uses OpenCV (calib3d); no OpenCV
// type appears in this header.
//
// Pixel convention (geometry/camera.h): pixel (0,0) covers [0,1)x[0,1), a point
// p_in_cam projects to u = fx x / z + cx, v = fy y / z + cy. OpenCV's PnP works
// in the same continuous coordinates (it has no notion of pixel centres), so
// pixels are passed through unchanged; a cell's centre is cell * (c + 0.5, r + 0.5).
//
// Determinism: cv::solvePnPRansac (the classic, non-USAC path used here) draws
// its samples from an RNG it seeds itself on every call, not from cv::theRNG(),
// and runs on the calling thread; the same inputs give the same pose bytes on
// every call and thread. cv::setNumThreads is left as the caller set it.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"

namespace posecompass {

struct PnpOptions {
  int iterations = 256;              // most RANSAC hypotheses (fewer once `confidence` is met)
  double inlier_threshold_px = 6.0;  // reprojection error of an inlier, pixels of the camera given
  double confidence = 0.999;         // RANSAC stops early at this probability, in (0, 1)
  int min_inliers = 8;               // fewer inliers (or correspondences): no pose; >= 4
  bool refine = true;                // Levenberg-Marquardt on the inliers (reprojection error)

  // Throws InputError naming the field unless every value is in its range.
  void Check() const;
};

struct PnpResult {
  bool found = false;       // a pose with at least min_inliers inliers
  Pose world_from_cam;      // OpenCV camera axes, metres; identity unless found
  int inliers = 0;          // correspondences within the threshold of the returned pose (0 if none)
  int correspondences = 0;  // finite correspondences given to RANSAC
};

// The pose of a camera that sees world_points[i] (world frame, metres) at
// pixels[i] (the continuous convention above) through `camera` (no distortion).
// Pairs with a non-finite coordinate are skipped (not counted in
// `correspondences`); fewer finite pairs than min_inliers, or degenerate
// geometry, give found == false. An inlier has reprojection error <=
// inlier_threshold_px and positive depth. Minimal solver: AP3P (4 points); the
// RANSAC winner is re-estimated by EPnP on its inliers (OpenCV, from float
// copies), then (refine) by up to two rounds of Levenberg-Marquardt in double,
// each on the inliers of the pose before it.
// Throws InputError for mismatched sizes, a bad camera or bad options.
PnpResult SolvePnpRansac(const std::vector<Eigen::Vector3d>& world_points,
                         const std::vector<Eigen::Vector2d>& pixels,
                         const Intrinsics& camera,
                         const PnpOptions& options = {});

// SolvePnpRansac over a scene-coordinate map of cols x rows cells of
// `cell` x `cell` pixels. points [rows * cols], row-major, world frame, metres;
// valid [rows * cols], non-zero where the cell has a prediction. Cell (c, r)
// is seen at its centre, pixel (cell * (c + 0.5), cell * (r + 0.5)): (8c+4, 8r+4).
// `camera` is the camera of the whole image; the grid is taken to cover that
// image, so a camera of another size than (cols * cell) x (rows * cell) is
// resized to it first (Intrinsics::Resized: fx, cx by the width ratio, fy, cy
// by the height ratio), and inlier_threshold_px is in the grid's pixels.
// Throws InputError for sizes that disagree, cols, rows or cell < 1, a bad
// camera or bad options.
PnpResult SolvePnpFromCells(const std::vector<Eigen::Vector3f>& points,
                            const std::vector<uint8_t>& valid,
                            int cols,
                            int rows,
                            const Intrinsics& camera,
                            int cell = 8,
                            const PnpOptions& options = {});

// How well world_from_cam explains a scene-coordinate map (cells as in
// SolvePnpFromCells): the soft inlier count over the valid cells,
// sum s / (s + chord^2), chord^2 = 2 (1 - cos a) with a the angle between the
// cell's ray (through its centre, turned into the world) and the direction
// from the camera centre to the cell's point; s = scale (0.01: about 5.7
// degrees). Every valid cell weighs the same, so two poses are compared by the
// map alone. A point at the camera centre counts 0.
double PoseSupport(const std::vector<Eigen::Vector3f>& points,
                   const std::vector<uint8_t>& valid,
                   int cols,
                   int rows,
                   const Intrinsics& camera,
                   const Pose& world_from_cam,
                   int cell = 8,
                   double scale = 0.01);

// The index of the pose of `poses` with the largest PoseSupport on the map
// (the first of equals); throws InputError for no poses or a bad map.
size_t MostSupportedPose(const std::vector<Eigen::Vector3f>& points,
                         const std::vector<uint8_t>& valid,
                         int cols,
                         int rows,
                         const Intrinsics& camera,
                         const std::vector<Pose>& poses,
                         int cell = 8);

}  // namespace posecompass
