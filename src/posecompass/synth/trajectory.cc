#include "posecompass/synth/trajectory.h"

#include <array>
#include <cmath>

#include "posecompass/util/error.h"
#include "posecompass/util/random.h"

namespace posecompass {

namespace {

constexpr double kDegree = M_PI / 180.0;
constexpr int kHarmonics = 4;

// A smooth random function of s in [0, 1): a sum of a few sinusoids with random
// phases and amplitudes decaying with frequency.
struct SmoothSignal {
  std::array<double, kHarmonics> amplitude{};
  std::array<double, kHarmonics> phase{};
  double base_frequency = 1.0;

  SmoothSignal(CounterRng& rng, double frequency) : base_frequency(frequency) {
    for (int h = 0; h < kHarmonics; ++h) {
      amplitude[h] = (0.5 + rng.NextUniform()) / (h + 1);
      phase[h] = 2.0 * M_PI * rng.NextUniform();
    }
  }
  // In roughly [-1, 1].
  double operator()(double s) const {
    double sum = 0.0;
    double norm = 0.0;
    for (int h = 0; h < kHarmonics; ++h) {
      sum += amplitude[h] * std::sin(2.0 * M_PI * base_frequency * (h + 1) * s + phase[h]);
      norm += amplitude[h];
    }
    return sum / norm;
  }
};

// world_from_cam for a camera looking along yaw/pitch with a roll, OpenCV axes, world z up.
Eigen::Quaterniond LookRotation(double yaw, double pitch, double roll) {
  const Eigen::Vector3d forward(
      std::cos(yaw) * std::cos(pitch), std::sin(yaw) * std::cos(pitch), std::sin(pitch));
  const Eigen::Vector3d right = forward.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d world_from_cam;
  world_from_cam << right, down, forward;
  const Eigen::Matrix3d rolled =
      world_from_cam * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return Eigen::Quaterniond(rolled).normalized();
}

}  // namespace

void TrajectoryOptions::Check() const {
  PC_CHECK_INPUT(frames >= 2, "trajectory: need at least 2 frames (got {})", frames);
  PC_CHECK_INPUT(extent > 0 && std::isfinite(extent), "trajectory: extent must be positive");
}

std::vector<Pose> GenerateHandheldTrajectory(const TrajectoryOptions& options) {
  options.Check();
  CounterRng rng(options.seed, 0x7472616a, 0);  // "traj"
  const SmoothSignal wobble_x(rng, 3.0), wobble_y(rng, 3.0), wobble_z(rng, 2.0);
  const SmoothSignal yaw_sweep(rng, 5.0), pitch(rng, 4.0), roll(rng, 7.0);
  const double phase = 2.0 * M_PI * rng.NextUniform();
  std::vector<Pose> poses(options.frames);
  for (size_t i = 0; i < options.frames; ++i) {
    const double s = static_cast<double>(i) / static_cast<double>(options.frames);
    const double angle = 2.0 * M_PI * options.loops * s + phase;
    // An ellipse-like loop deformed by the smooth wobbles.
    const double radius = options.extent * (0.7 + 0.25 * wobble_x(s));
    Eigen::Vector3d centre(radius * std::cos(angle),
                           0.8 * radius * std::sin(angle) + 0.2 * options.extent * wobble_y(s),
                           options.height + options.height_range * wobble_z(s));
    for (int axis = 0; axis < 3; ++axis)
      centre[axis] += options.jitter * (2.0 * rng.NextUniform() - 1.0);
    // Looking roughly inwards-forward along the path, with a slow sweep.
    const double path_direction = angle + M_PI / 2.0;
    const double yaw = path_direction - 0.6 + options.look_around_deg * kDegree * yaw_sweep(s);
    poses[i].translation = centre;
    poses[i].rotation = LookRotation(yaw,
                                     options.pitch_deg * kDegree * pitch(s) - 10.0 * kDegree,
                                     options.roll_deg * kDegree * roll(s));
  }
  return poses;
}

std::vector<Pose> SimulatePredictions(const std::vector<Pose>& poses,
                                      double min_error,
                                      double max_error,
                                      double degrees_per_metre,
                                      uint64_t seed) {
  CounterRng rng(seed, 0x70726564, 0);  // "pred"
  const SmoothSignal hardness(rng, 3.0);
  std::vector<Pose> predictions(poses.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    const double s = static_cast<double>(i) / static_cast<double>(poses.size());
    const double level = 0.5 * (1.0 + hardness(s));
    const double error = min_error + (max_error - min_error) * level * level;
    CounterRng draw(seed, i, 1);
    Eigen::Vector3d direction(
        draw.NextSymmetric(1.0), draw.NextSymmetric(1.0), draw.NextSymmetric(1.0));
    if (direction.norm() < 1e-9) direction = Eigen::Vector3d::UnitX();
    Eigen::Vector3d axis(draw.NextSymmetric(1.0), draw.NextSymmetric(1.0), draw.NextSymmetric(1.0));
    if (axis.norm() < 1e-9) axis = Eigen::Vector3d::UnitZ();
    const double magnitude = error * (0.5 + draw.NextUniform());
    predictions[i].translation = poses[i].translation + magnitude * direction.normalized();
    predictions[i].rotation =
        (poses[i].rotation * Eigen::Quaterniond(Eigen::AngleAxisd(
                                 magnitude * degrees_per_metre * kDegree, axis.normalized())))
            .normalized();
  }
  return predictions;
}

}  // namespace posecompass
