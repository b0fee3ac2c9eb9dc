#include "posecompass/pnp/pnp.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <opencv2/core.hpp>
#include <string>
#include <thread>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/util/error.h"
#include "posecompass/util/random.h"

namespace posecompass {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A pose anywhere in a 3 m box, turned by up to 180 degrees about each axis.
Pose RandomPose(CounterRng& rng) {
  Pose world_from_cam;
  world_from_cam.rotation = Eigen::Quaterniond(
      EulerZyxRotation(rng.NextSymmetric(kPi), rng.NextSymmetric(kPi), rng.NextSymmetric(kPi)));
  world_from_cam.translation =
      Eigen::Vector3d(rng.NextSymmetric(1.5), rng.NextSymmetric(1.5), rng.NextSymmetric(1.5));
  return world_from_cam;
}

// The world point seen at `pixel` at depth z (metres) by `camera` at `world_from_cam`.
Eigen::Vector3d Unproject(const Pose& world_from_cam,
                          const Intrinsics& camera,
                          const Eigen::Vector2d& pixel,
                          double z) {
  const Eigen::Vector3d p_in_cam(
      (pixel.x() - camera.cx) / camera.fx * z, (pixel.y() - camera.cy) / camera.fy * z, z);
  return world_from_cam * p_in_cam;
}

struct Problem {
  Pose world_from_cam;
  std::vector<Eigen::Vector3d> world_points;  // [N], metres
  std::vector<Eigen::Vector2d> pixels;        // [N], continuous pixel coordinates
  int true_inliers = 0;
};

// `count` correspondences at depths 0.5-3.5 m; the first outlier_ratio of them
// are outliers (pixel moved by 30-200 px); the others get uniform noise of
// +-noise_px per axis.
Problem MakeProblem(uint64_t seed, int count, double outlier_ratio, double noise_px) {
  CounterRng rng(seed, 0, 0);
  const Intrinsics camera = SevenScenesIntrinsics();
  Problem problem;
  problem.world_from_cam = RandomPose(rng);
  const int outliers = static_cast<int>(std::lround(count * outlier_ratio));
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector2d pixel(rng.NextUniform() * camera.width,
                                rng.NextUniform() * camera.height);
    problem.world_points.push_back(
        Unproject(problem.world_from_cam, camera, pixel, 0.5 + 3.0 * rng.NextUniform()));
    Eigen::Vector2d observed = pixel;
    if (i < outliers) {
      const double angle = rng.NextSymmetric(kPi);
      const double shift = 30.0 + 170.0 * rng.NextUniform();
      observed += shift * Eigen::Vector2d(std::cos(angle), std::sin(angle));
    } else {
      observed += Eigen::Vector2d(rng.NextSymmetric(noise_px), rng.NextSymmetric(noise_px));
    }
    problem.pixels.push_back(observed);
  }
  problem.true_inliers = count - outliers;
  return problem;
}

double TranslationError(const Pose& a, const Pose& b) {
  return (a.translation - b.translation).norm();
}

// The rotation angle between a and b, radians, also where GeodesicAngle's acos
// (resolution ~4e-8 near 0) cannot resolve it: ||log(Ra^T Rb)|| ~ |Ra^T Rb - I|_F / sqrt(2).
double RotationError(const Pose& a, const Pose& b) {
  return (a.RotationMatrix().transpose() * b.RotationMatrix() - Eigen::Matrix3d::Identity())
             .norm() /
         std::sqrt(2.0);
}

bool SameBytes(const PnpResult& a, const PnpResult& b) {
  return a.found == b.found && a.inliers == b.inliers && a.correspondences == b.correspondences &&
         std::memcmp(a.world_from_cam.rotation.coeffs().data(),
                     b.world_from_cam.rotation.coeffs().data(),
                     4 * sizeof(double)) == 0 &&
         std::memcmp(a.world_from_cam.translation.data(),
                     b.world_from_cam.translation.data(),
                     3 * sizeof(double)) == 0;
}

// Exact doubles and LM in double: errors of ~1e-15 m / rad are seen; 1e-10
// leaves a wide margin and still fails a pose left at OpenCV's float-precision
// EPnP (~3e-8 here, see the unrefined case) or a half-converged LM.
TEST(Pnp, ExactCorrespondencesGiveThePose) {
  for (uint64_t seed = 1; seed <= 10; ++seed) {
    const Problem problem = MakeProblem(seed, 100, 0.0, 0.0);
    const PnpResult result =
        SolvePnpRansac(problem.world_points, problem.pixels, SevenScenesIntrinsics());
    ASSERT_TRUE(result.found) << "seed " << seed;
    EXPECT_EQ(result.inliers, 100);
    EXPECT_EQ(result.correspondences, 100);
    EXPECT_LT(TranslationError(result.world_from_cam, problem.world_from_cam), 1e-10);
    EXPECT_LT(RotationError(result.world_from_cam, problem.world_from_cam), 1e-10);
    EXPECT_GE(result.world_from_cam.rotation.w(), 0.0);
  }
}

// Without LM the pose is EPnP on the inliers, computed by OpenCV from float
// copies of the points (~3e-8 seen).
TEST(Pnp, UnrefinedPoseIsCloseOnExactData) {
  const Problem problem = MakeProblem(3, 100, 0.0, 0.0);
  PnpOptions options;
  options.refine = false;
  const PnpResult result =
      SolvePnpRansac(problem.world_points, problem.pixels, SevenScenesIntrinsics(), options);
  ASSERT_TRUE(result.found);
  EXPECT_LT(TranslationError(result.world_from_cam, problem.world_from_cam), 1e-6);
  EXPECT_LT(RotationError(result.world_from_cam, problem.world_from_cam), 1e-6);
}

// 40% outliers and +-1 px noise in a 3 m scene: 1 cm and 0.2 degrees, with the
// inliers found close to the true ones (the threshold is 6 px; outliers moved by
// at least 30 px cannot pass for inliers).
TEST(Pnp, OutliersAndNoise) {
  for (uint64_t seed = 11; seed <= 20; ++seed) {
    const Problem problem = MakeProblem(seed, 300, 0.4, 1.0);
    const PnpResult result =
        SolvePnpRansac(problem.world_points, problem.pixels, SevenScenesIntrinsics());
    ASSERT_TRUE(result.found) << "seed " << seed;
    EXPECT_LT(TranslationError(result.world_from_cam, problem.world_from_cam), 0.01);
    EXPECT_LT(GeodesicAngle(result.world_from_cam.rotation, problem.world_from_cam.rotation),
              0.2 * kPi / 180.0);
    EXPECT_EQ(result.inliers, problem.true_inliers) << "seed " << seed;
    EXPECT_EQ(result.correspondences, 300);
  }
}

TEST(Pnp, TooFewCorrespondencesGiveNoPose) {
  const Problem problem = MakeProblem(4, 7, 0.0, 0.0);
  const PnpResult result =
      SolvePnpRansac(problem.world_points, problem.pixels, SevenScenesIntrinsics());
  EXPECT_FALSE(result.found);
  EXPECT_EQ(result.correspondences, 7);
  EXPECT_EQ(result.inliers, 0);
  EXPECT_FALSE(SolvePnpRansac({}, {}, SevenScenesIntrinsics()).found);
  PnpOptions options;
  options.min_inliers = 4;
  EXPECT_TRUE(
      SolvePnpRansac(problem.world_points, problem.pixels, SevenScenesIntrinsics(), options).found);
}

// Only outliers: no pose reaches min_inliers (20 here; the chance of 20 random
// pixels within 6 px of one hypothesis' projections is negligible).
TEST(Pnp, OutliersOnlyGiveNoPose) {
  const Problem problem = MakeProblem(5, 200, 1.0, 0.0);
  PnpOptions options;
  options.min_inliers = 20;
  const PnpResult result =
      SolvePnpRansac(problem.world_points, problem.pixels, SevenScenesIntrinsics(), options);
  EXPECT_FALSE(result.found);
  EXPECT_EQ(result.correspondences, 200);
}

// All points on one line: degenerate, found == false rather than an exception.
TEST(Pnp, CollinearPointsGiveNoPose) {
  std::vector<Eigen::Vector3d> world_points;
  std::vector<Eigen::Vector2d> pixels;
  for (int i = 0; i < 50; ++i) {
    world_points.emplace_back(0.0, 0.0, 1.0 + 0.05 * i);
    pixels.emplace_back(320.0, 240.0);
  }
  EXPECT_FALSE(SolvePnpRansac(world_points, pixels, SevenScenesIntrinsics()).found);
}

TEST(Pnp, NonFiniteCorrespondencesAreSkipped) {
  const Problem problem = MakeProblem(6, 100, 0.3, 0.5);
  const PnpResult clean =
      SolvePnpRansac(problem.world_points, problem.pixels, SevenScenesIntrinsics());
  ASSERT_TRUE(clean.found);
  std::vector<Eigen::Vector3d> world_points;
  std::vector<Eigen::Vector2d> pixels;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < problem.pixels.size(); ++i) {
    if (i % 10 == 0) {
      world_points.emplace_back(nan, 0.0, 1.0);
      pixels.emplace_back(100.0, 100.0);
      world_points.emplace_back(0.0, 0.0, 1.0);
      pixels.emplace_back(inf, 100.0);
    }
    world_points.push_back(problem.world_points[i]);
    pixels.push_back(problem.pixels[i]);
  }
  const PnpResult dirty = SolvePnpRansac(world_points, pixels, SevenScenesIntrinsics());
  EXPECT_TRUE(SameBytes(clean, dirty));
  EXPECT_EQ(dirty.correspondences, 100);
}

// A 20x15 grid of 8-pixel cells (a 160x120 image) seen through the 7-Scenes
// camera given at 640x480; invalid cells hold garbage.
struct Grid {
  Pose world_from_cam;
  std::vector<Eigen::Vector3f> points;  // [15 * 20], world frame, metres
  std::vector<uint8_t> valid;           // [15 * 20]
  static constexpr int kCols = 20;
  static constexpr int kRows = 15;
};

Grid MakeGrid(uint64_t seed) {
  CounterRng rng(seed, 1, 0);
  const Intrinsics grid_camera = SevenScenesIntrinsics().Resized(160, 120);
  Grid grid;
  grid.world_from_cam = RandomPose(rng);
  for (int r = 0; r < Grid::kRows; ++r) {
    for (int c = 0; c < Grid::kCols; ++c) {
      const Eigen::Vector2d centre(8 * c + 4, 8 * r + 4);
      const double z = 0.5 + 3.0 * rng.NextUniform();
      const bool valid = rng.NextUniform() < 0.8;
      grid.points.push_back(
          valid ? Unproject(grid.world_from_cam, grid_camera, centre, z).cast<float>()
                : Eigen::Vector3f(1e6f, -3.0f, std::numeric_limits<float>::quiet_NaN()));
      grid.valid.push_back(valid ? 1 : 0);
    }
  }
  return grid;
}

TEST(Pnp, CellGridAgreesWithPointsAndTruth) {
  const Grid grid = MakeGrid(7);
  const PnpResult from_cells =
      SolvePnpFromCells(grid.points, grid.valid, Grid::kCols, Grid::kRows, SevenScenesIntrinsics());
  ASSERT_TRUE(from_cells.found);
  // Float points: ~1e-7 m of rounding at 3 m moves the pose by ~1e-8 (seen);
  // cell centres off by half a cell (4 px at f = 131) in x move it by ~3 mm
  // and ~1.5 degrees (seen).
  EXPECT_LT(TranslationError(from_cells.world_from_cam, grid.world_from_cam), 1e-6);
  EXPECT_LT(RotationError(from_cells.world_from_cam, grid.world_from_cam), 1e-6);

  std::vector<Eigen::Vector3d> world_points;
  std::vector<Eigen::Vector2d> pixels;
  for (int r = 0; r < Grid::kRows; ++r) {
    for (int c = 0; c < Grid::kCols; ++c) {
      if (!grid.valid[r * Grid::kCols + c]) continue;
      world_points.push_back(grid.points[r * Grid::kCols + c].cast<double>());
      pixels.emplace_back(8 * c + 4, 8 * r + 4);
    }
  }
  const PnpResult from_points =
      SolvePnpRansac(world_points, pixels, SevenScenesIntrinsics().Resized(160, 120));
  EXPECT_TRUE(SameBytes(from_cells, from_points));
  EXPECT_EQ(from_cells.correspondences, static_cast<int>(world_points.size()));
  EXPECT_EQ(from_cells.inliers, from_cells.correspondences);
}

// An exact map supports its own pose with every valid cell (the garbage of
// the invalid ones never counts), a pose moved away less the farther it is
// moved, and the most supported of two poses is the exact one, in either order.
TEST(Pnp, PoseSupportPrefersThePoseThatExplainsTheMap) {
  const Intrinsics camera = SevenScenesIntrinsics();
  for (uint64_t seed = 20; seed < 30; ++seed) {
    const Grid grid = MakeGrid(seed);
    const double valid = std::count(grid.valid.begin(), grid.valid.end(), 1);
    const double exact =
        PoseSupport(grid.points, grid.valid, Grid::kCols, Grid::kRows, camera, grid.world_from_cam);
    EXPECT_NEAR(exact, valid, 1e-3 * valid);
    double last = exact;
    for (const double step : {0.02, 0.1, 0.5}) {
      const Pose moved = PerturbPose(
          grid.world_from_cam, Eigen::Vector3d(step, -step, 0.5 * step), step, 0.0, -step);
      const double support =
          PoseSupport(grid.points, grid.valid, Grid::kCols, Grid::kRows, camera, moved);
      EXPECT_LT(support, last) << "step " << step;
      last = support;
      const std::vector<Pose> either = {moved, grid.world_from_cam};
      EXPECT_EQ(
          MostSupportedPose(grid.points, grid.valid, Grid::kCols, Grid::kRows, camera, either), 1u);
      const std::vector<Pose> other = {grid.world_from_cam, moved};
      EXPECT_EQ(MostSupportedPose(grid.points, grid.valid, Grid::kCols, Grid::kRows, camera, other),
                0u);
    }
  }
  const Grid grid = MakeGrid(3);
  EXPECT_THROW(MostSupportedPose(grid.points, grid.valid, Grid::kCols, Grid::kRows, camera, {}),
               InputError);
  EXPECT_THROW(PoseSupport(grid.points, {}, Grid::kCols, Grid::kRows, camera, grid.world_from_cam),
               InputError);
  EXPECT_THROW(
      PoseSupport(
          grid.points, grid.valid, Grid::kCols, Grid::kRows, camera, grid.world_from_cam, 8, 0.0),
      InputError);
}

// The same map read through a camera already at the grid's size: the same pose.
TEST(Pnp, CellGridCameraAtGridSize) {
  const Grid grid = MakeGrid(8);
  const PnpResult full =
      SolvePnpFromCells(grid.points, grid.valid, Grid::kCols, Grid::kRows, SevenScenesIntrinsics());
  const PnpResult small = SolvePnpFromCells(
      grid.points, grid.valid, Grid::kCols, Grid::kRows, SevenScenesIntrinsics().Resized(160, 120));
  EXPECT_TRUE(SameBytes(full, small));
}

TEST(Pnp, SameInputsSameBytes) {
  const Problem problem = MakeProblem(9, 300, 0.4, 1.0);
  const Intrinsics camera = SevenScenesIntrinsics();
  const PnpResult first = SolvePnpRansac(problem.world_points, problem.pixels, camera);
  // cv::theRNG() is not what RANSAC draws from: moving it changes nothing.
  cv::theRNG().state = 12345;
  cv::theRNG().next();
  const PnpResult second = SolvePnpRansac(problem.world_points, problem.pixels, camera);
  EXPECT_TRUE(SameBytes(first, second));
  PnpResult on_thread[2];
  std::thread a(
      [&] { on_thread[0] = SolvePnpRansac(problem.world_points, problem.pixels, camera); });
  std::thread b(
      [&] { on_thread[1] = SolvePnpRansac(problem.world_points, problem.pixels, camera); });
  a.join();
  b.join();
  EXPECT_TRUE(SameBytes(first, on_thread[0]));
  EXPECT_TRUE(SameBytes(first, on_thread[1]));
}

// The InputError's message names `field`.
template <typename Call>
void ExpectInputErrorNaming(Call call, const std::string& field) {
  try {
    call();
    ADD_FAILURE() << "no InputError for " << field;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
}

TEST(Pnp, BadOptionsThrow) {
  const Problem problem = MakeProblem(10, 50, 0.0, 0.0);
  const auto solve_with = [&](const PnpOptions& options) {
    return [&problem, options] {
      SolvePnpRansac(problem.world_points, problem.pixels, SevenScenesIntrinsics(), options);
    };
  };
  PnpOptions options;
  options.iterations = 0;
  ExpectInputErrorNaming(solve_with(options), "iterations");
  options = {};
  options.inlier_threshold_px = 0.0;
  ExpectInputErrorNaming(solve_with(options), "inlier_threshold_px");
  options.inlier_threshold_px = std::numeric_limits<double>::quiet_NaN();
  ExpectInputErrorNaming(solve_with(options), "inlier_threshold_px");
  options = {};
  options.confidence = 1.0;
  ExpectInputErrorNaming(solve_with(options), "confidence");
  options.confidence = 0.0;
  ExpectInputErrorNaming(solve_with(options), "confidence");
  options = {};
  options.min_inliers = 3;
  ExpectInputErrorNaming(solve_with(options), "min_inliers");
  EXPECT_NO_THROW(PnpOptions{}.Check());
}

TEST(Pnp, BadInputsThrow) {
  const Problem problem = MakeProblem(10, 50, 0.0, 0.0);
  std::vector<Eigen::Vector2d> short_pixels(problem.pixels.begin(), problem.pixels.end() - 1);
  EXPECT_THROW(SolvePnpRansac(problem.world_points, short_pixels, SevenScenesIntrinsics()),
               InputError);
  Intrinsics bad_camera = SevenScenesIntrinsics();
  bad_camera.fx = 0.0;
  EXPECT_THROW(SolvePnpRansac(problem.world_points, problem.pixels, bad_camera), InputError);
  const Grid grid = MakeGrid(11);
  const Intrinsics camera = SevenScenesIntrinsics();
  EXPECT_THROW(SolvePnpFromCells(grid.points, grid.valid, 19, 15, camera), InputError);
  EXPECT_THROW(SolvePnpFromCells(grid.points, {}, 20, 15, camera), InputError);
  EXPECT_THROW(SolvePnpFromCells(grid.points, grid.valid, 20, 15, camera, 0), InputError);
  EXPECT_THROW(SolvePnpFromCells(grid.points, grid.valid, 20, 15, camera, 1 << 30), InputError);
  EXPECT_THROW(SolvePnpFromCells(grid.points, grid.valid, 20, 15, bad_camera), InputError);
}

}  // namespace
}  // namespace posecompass
