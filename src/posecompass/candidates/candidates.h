// Stage 1 of DESIGN §4: the candidate pool, M perturbations of every training
// pose inside a trajectory-constrained neighbourhood.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "posecompass/geometry/pose.h"
#include "posecompass/geometry/scene_scale.h"
#include "posecompass/io/pose_table.h"

namespace posecompass {

enum class CandidatePreset { kIndoor, kOutdoor };

// "indoor", "outdoor": the one place these names live. Parsing throws
// InputError naming `where` for any other name.
std::string_view CandidatePresetName(CandidatePreset preset);
CandidatePreset ParseCandidatePreset(std::string_view name, std::string_view where);
std::vector<std::string> CandidatePresetNames();

// The TrajectoryExtent the unstated-scale rule assumes for a preset's scenes:
// kIndoorTypicalExtentM or kOutdoorTypicalExtentM (geometry/scene_scale.h).
double TypicalExtentMetres(CandidatePreset preset);

// The pool as GenerateCandidates draws it. Lengths are in the dataset's units:
// metres for a metric dataset; CandidatePoolOptions::Resolve converts the
// metre-valued settings with the dataset's SceneScale.
struct CandidateOptions {
  int pool_size = 10000;           // target pool size; M = ceil(pool_size / N)
  int per_pose = 0;                // M directly when > 0 (overrides pool_size)
  double max_translation = 0.20;   // dt: each centre axis moves by U(-dt, dt), world axes, units
  double max_rotation_deg = 10.0;  // dr: each Euler angle ~ U(-dr, dr), degrees, camera frame
  double box_margin = 0.20;  // centres clamped to the training bounding box grown by this, units
  uint64_t seed = 0;         // stream seed; candidate (i, m) uses the stream (seed, i, m)

  // The preset's dt, dr and margin (indoor 0.20 m / 10 deg / 0.20 m, outdoor 1.50 m / 4 deg / 1.0
  // m).
  static CandidateOptions ForPreset(CandidatePreset preset);
  // Throws InputError naming the field for nonsense values.
  void Check() const;
  // M for a training set of n poses.
  int PerPose(size_t n) const;
};

// The pool as a user asks for it: a preset whose dt, dr and margin any value
// given explicitly overrides (the flags of `candidates`, the config of `run`).
struct CandidatePoolOptions {
  CandidatePreset preset = CandidatePreset::kIndoor;  // gives dt, dr and the margin not set below
  int pool_size = 10000;                              // target pool size; M = ceil(pool_size / N)
  int per_pose = 0;                                   // M directly when > 0 (overrides pool_size)
  std::optional<double> max_translation;              // dt, metres; unset: the preset's
  std::optional<double> max_rotation_deg;             // dr, degrees; unset: the preset's
  std::optional<double> box_margin;                   // metres; unset: the preset's

  // The preset's options with the values that are set, drawn from `seed`;
  // dt and the margin (metres) converted to scene units with `scale` once
  // (exactly the metres for a metric dataset).
  CandidateOptions Resolve(uint64_t seed, const SceneScale& scale = {}) const;
};

struct Candidate {
  std::string name;     // cand-<i>-<m>
  Pose world_from_cam;  // OpenCV axes
  size_t source = 0;    // index i of the training pose it perturbs
  int draw = 0;         // m
};

// Axis-aligned bounding box of the training centres grown by `margin`.
struct CentreBox {
  Eigen::Vector3d min;
  Eigen::Vector3d max;
};
CentreBox TrainingCentreBox(const std::vector<Pose>& training, double margin);

// Candidate (i, m). Draw order from the stream (seed, i, m): u_x, u_y, u_z,
// then the Euler angles a (about x), b (about y), c (about z); R' = R Rz(c) Ry(b) Rx(a).
Candidate MakeCandidate(const Pose& training_pose,
                        size_t i,
                        int m,
                        const CentreBox& box,
                        const CandidateOptions& options);

// The whole pool: exactly M x N candidates ordered by i then m (parallel, and
// identical for any thread count).
std::vector<Candidate> GenerateCandidates(const std::vector<Pose>& training,
                                          const CandidateOptions& options);

// candidates.csv (DESIGN §4): the pool with a `source` column holding the name
// of the training frame each candidate perturbs (`training_names[source]`).
PoseTable CandidateTable(const std::vector<Candidate>& pool,
                         const std::vector<std::string>& training_names);

}  // namespace posecompass
