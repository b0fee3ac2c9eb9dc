#include "posecompass/candidates/candidates.h"

#include <tbb/parallel_for.h>

#include <cmath>
#include <limits>

#include "posecompass/util/error.h"
#include "posecompass/util/random.h"

namespace posecompass {
namespace {

struct PresetName {
  CandidatePreset preset;
  const char* name;
};
constexpr PresetName kPresetNames[] = {{CandidatePreset::kIndoor, "indoor"},
                                       {CandidatePreset::kOutdoor, "outdoor"}};

}  // namespace

std::string_view CandidatePresetName(CandidatePreset preset) {
  for (const PresetName& entry : kPresetNames) {
    if (entry.preset == preset) return entry.name;
  }
  return "unknown";
}

CandidatePreset ParseCandidatePreset(std::string_view name, std::string_view where) {
  for (const PresetName& entry : kPresetNames) {
    if (name == entry.name) return entry.preset;
  }
  ThrowInputError("{}: '{}' is neither indoor nor outdoor", where, name);
}

std::vector<std::string> CandidatePresetNames() {
  std::vector<std::string> names;
  for (const PresetName& entry : kPresetNames) names.emplace_back(entry.name);
  return names;
}

double TypicalExtentMetres(CandidatePreset preset) {
  return preset == CandidatePreset::kOutdoor ? kOutdoorTypicalExtentM : kIndoorTypicalExtentM;
}

CandidateOptions CandidatePoolOptions::Resolve(uint64_t seed, const SceneScale& scale) const {
  CandidateOptions options = CandidateOptions::ForPreset(preset);
  options.pool_size = pool_size;
  options.per_pose = per_pose;
  if (max_translation) options.max_translation = *max_translation;
  if (max_rotation_deg) options.max_rotation_deg = *max_rotation_deg;
  if (box_margin) options.box_margin = *box_margin;
  options.Check();  // while dt and the margin are still the metres its messages name
  options.max_translation = scale.ToUnits(options.max_translation);
  options.box_margin = scale.ToUnits(options.box_margin);
  options.seed = seed;
  return options;
}

CandidateOptions CandidateOptions::ForPreset(CandidatePreset preset) {
  CandidateOptions options;
  if (preset == CandidatePreset::kOutdoor) {
    options.max_translation = 1.50;
    options.max_rotation_deg = 4.0;
    options.box_margin = 1.0;
  }
  return options;
}

void CandidateOptions::Check() const {
  PC_CHECK_INPUT(per_pose > 0 || pool_size > 0, "--pool-size must be positive (got {})", pool_size);
  PC_CHECK_INPUT(per_pose >= 0, "--per-pose must be positive (got {})", per_pose);
  PC_CHECK_INPUT(std::isfinite(max_translation) && max_translation >= 0,
                 "--max-translation must be a non-negative number of metres (got {})",
                 max_translation);
  PC_CHECK_INPUT(
      std::isfinite(max_rotation_deg) && max_rotation_deg >= 0 && max_rotation_deg <= 180,
      "--max-rotation-deg must be in [0, 180] (got {})",
      max_rotation_deg);
  PC_CHECK_INPUT(std::isfinite(box_margin) && box_margin >= 0,
                 "--box-margin must be a non-negative number of metres (got {})",
                 box_margin);
}

int CandidateOptions::PerPose(size_t n) const {
  if (per_pose > 0) return per_pose;
  return static_cast<int>((static_cast<size_t>(pool_size) + n - 1) / n);
}

CentreBox TrainingCentreBox(const std::vector<Pose>& training, double margin) {
  CentreBox box{Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()),
                Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity())};
  for (const Pose& pose : training) {
    box.min = box.min.cwiseMin(pose.translation);
    box.max = box.max.cwiseMax(pose.translation);
  }
  box.min.array() -= margin;
  box.max.array() += margin;
  return box;
}

Candidate MakeCandidate(const Pose& training_pose,
                        size_t i,
                        int m,
                        const CentreBox& box,
                        const CandidateOptions& options) {
  CounterRng rng(options.seed, i, static_cast<uint64_t>(m));
  const double dt = options.max_translation;
  const double dr = options.max_rotation_deg * M_PI / 180.0;
  Eigen::Vector3d offset;
  offset.x() = rng.NextSymmetric(dt);
  offset.y() = rng.NextSymmetric(dt);
  offset.z() = rng.NextSymmetric(dt);
  const double a = rng.NextSymmetric(dr);
  const double b = rng.NextSymmetric(dr);
  const double c = rng.NextSymmetric(dr);
  Candidate candidate;
  candidate.name = "cand-" + std::to_string(i) + "-" + std::to_string(m);
  candidate.world_from_cam = PerturbPose(training_pose, offset, a, b, c);
  candidate.world_from_cam.translation =
      candidate.world_from_cam.translation.cwiseMax(box.min).cwiseMin(box.max);
  candidate.source = i;
  candidate.draw = m;
  return candidate;
}

std::vector<Candidate> GenerateCandidates(const std::vector<Pose>& training,
                                          const CandidateOptions& options) {
  options.Check();
  PC_CHECK_INPUT(!training.empty(), "the training set is empty: no candidates to draw");
  const int per_pose = options.PerPose(training.size());
  const CentreBox box = TrainingCentreBox(training, options.box_margin);
  std::vector<Candidate> pool(training.size() * static_cast<size_t>(per_pose));
  tbb::parallel_for(tbb::blocked_range<size_t>(0, training.size()),
                    [&](const tbb::blocked_range<size_t>& range) {
                      for (size_t i = range.begin(); i != range.end(); ++i) {
                        for (int m = 0; m < per_pose; ++m) {
                          pool[i * per_pose + m] = MakeCandidate(training[i], i, m, box, options);
                        }
                      }
                    });
  return pool;
}

PoseTable CandidateTable(const std::vector<Candidate>& pool,
                         const std::vector<std::string>& training_names) {
  PoseTable table;
  table.extra_columns = {"source"};
  for (const Candidate& candidate : pool) {
    table.Add(candidate.name, candidate.world_from_cam, {training_names[candidate.source]});
  }
  return table;
}

}  // namespace posecompass
