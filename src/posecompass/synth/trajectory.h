// Generators of realistic camera trajectories with known answers, for tests,
// benchmarks and the demo: a smooth hand-held path whose orientation also varies.
#pragma once

#include <cstdint>
#include <vector>

#include "posecompass/geometry/pose.h"

namespace posecompass {

struct TrajectoryOptions {
  size_t frames = 1000;         // number of poses
  double extent = 2.0;          // half-size of the region the path wanders in, metres (x, y)
  double height = 1.4;          // mean camera height, metres (world z up)
  double height_range = 0.3;    // amplitude of the height variation, metres
  double loops = 2.0;           // how many times the path circles the region
  double look_around_deg = 50;  // amplitude of the yaw sweep away from the path direction, degrees
  double pitch_deg = 15;        // amplitude of the pitch variation, degrees
  double roll_deg = 5;          // amplitude of the roll jitter, degrees
  double jitter = 0.005;        // hand shake of the centre, metres
  uint64_t seed = 0;

  void Check() const;
};

// A smooth path: random low-frequency Fourier terms in x, y and z around a loop,
// the camera (OpenCV axes, world z up) looking roughly along the path with a slow
// yaw sweep, pitch and roll, plus small hand shake. Deterministic in the seed.
std::vector<Pose> GenerateHandheldTrajectory(const TrajectoryOptions& options);

// Simulated pose-regressor predictions: each pose moved by an error whose size
// varies smoothly along the path between `min_error` and `max_error` metres
// (and the same number of degrees per metre as `degrees_per_metre`), so some parts
// of the trajectory are "hard". Deterministic in the seed.
std::vector<Pose> SimulatePredictions(const std::vector<Pose>& poses,
                                      double min_error,
                                      double max_error,
                                      double degrees_per_metre,
                                      uint64_t seed);

}  // namespace posecompass
