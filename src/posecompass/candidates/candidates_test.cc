#include "posecompass/candidates/candidates.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <random>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

std::vector<Pose> Trajectory(int n) {
  std::vector<Pose> poses(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double s = 0.05 * i;
    poses[i].translation = Eigen::Vector3d(std::cos(s), std::sin(s), 0.1 * s);
    poses[i].rotation = Eigen::Quaterniond(Eigen::AngleAxisd(s, Eigen::Vector3d::UnitY()));
  }
  return poses;
}

bool SamePool(const std::vector<Candidate>& a, const std::vector<Candidate>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].name != b[i].name || a[i].source != b[i].source ||
        a[i].world_from_cam.translation != b[i].world_from_cam.translation ||
        a[i].world_from_cam.rotation.coeffs() != b[i].world_from_cam.rotation.coeffs()) {
      return false;
    }
  }
  return true;
}

TEST(Candidates, CountNamesAndOrder) {
  const auto training = Trajectory(30);
  CandidateOptions options;
  options.pool_size = 100;  // M = ceil(100 / 30) = 4: exactly 120 rows, not truncated
  const auto pool = GenerateCandidates(training, options);
  ASSERT_EQ(pool.size(), 120u);
  EXPECT_EQ(pool[0].name, "cand-0-0");
  EXPECT_EQ(pool[5].name, "cand-1-1");
  EXPECT_EQ(pool[119].name, "cand-29-3");
  EXPECT_EQ(pool[5].source, 1u);
  options.per_pose = 2;
  EXPECT_EQ(GenerateCandidates(training, options).size(), 60u);
}

TEST(Candidates, SamePoolOnAnyThreadCount) {
  const auto training = Trajectory(500);
  CandidateOptions options;
  options.seed = 42;
  std::vector<Candidate> one;
  std::vector<Candidate> many;
  {
    tbb::global_control control(tbb::global_control::max_allowed_parallelism, 1);
    one = GenerateCandidates(training, options);
  }
  {
    tbb::global_control control(tbb::global_control::max_allowed_parallelism, 4);
    many = GenerateCandidates(training, options);
  }
  EXPECT_TRUE(SamePool(one, many));
  // Any single candidate is generated identically on its own (shards, subsets).
  const CentreBox box = TrainingCentreBox(training, options.box_margin);
  const Candidate alone = MakeCandidate(training[123], 123, 7, box, options);
  EXPECT_TRUE(SamePool({alone}, {one[123 * options.PerPose(500) + 7]}));
  options.seed = 43;
  EXPECT_FALSE(SamePool(one, GenerateCandidates(training, options)));
}

TEST(Candidates, PerturbationsStayInsideTheirBounds) {
  const auto training = Trajectory(200);
  CandidateOptions options;
  options.per_pose = 20;
  options.box_margin = 0.05;
  const auto pool = GenerateCandidates(training, options);
  const CentreBox box = TrainingCentreBox(training, options.box_margin);
  const double dr = options.max_rotation_deg * M_PI / 180.0;
  double max_offset = 0.0;
  int clamped = 0;
  for (const Candidate& candidate : pool) {
    const Pose& source = training[candidate.source];
    const Eigen::Vector3d offset = candidate.world_from_cam.translation - source.translation;
    max_offset = std::max(max_offset, offset.cwiseAbs().maxCoeff());
    EXPECT_LE(offset.cwiseAbs().maxCoeff(), options.max_translation + 1e-12);
    EXPECT_TRUE((candidate.world_from_cam.translation.array() >= box.min.array() - 1e-12).all());
    EXPECT_TRUE((candidate.world_from_cam.translation.array() <= box.max.array() + 1e-12).all());
    if (((candidate.world_from_cam.translation - box.min).array().abs() < 1e-12).any() ||
        ((candidate.world_from_cam.translation - box.max).array().abs() < 1e-12).any()) {
      ++clamped;
    }
    // R^T R' = Rz(c) Ry(b) Rx(a) with every angle in [-dr, dr].
    const Eigen::Matrix3d relative =
        source.RotationMatrix().transpose() * candidate.world_from_cam.RotationMatrix();
    const double b = -std::asin(std::clamp(relative(2, 0), -1.0, 1.0));
    const double a = std::atan2(relative(2, 1), relative(2, 2));
    const double c = std::atan2(relative(1, 0), relative(0, 0));
    EXPECT_LE(std::abs(a), dr + 1e-9);
    EXPECT_LE(std::abs(b), dr + 1e-9);
    EXPECT_LE(std::abs(c), dr + 1e-9);
  }
  EXPECT_GT(max_offset, 0.9 * options.max_translation);  // the range is used
  EXPECT_GT(clamped, 0);  // the thin box (z range 2 cm + margins) clamps some centres
}

TEST(Candidates, OptionsAreChecked) {
  CandidateOptions options;
  options.max_translation = -1;
  EXPECT_THROW(options.Check(), InputError);
  options = CandidateOptions::ForPreset(CandidatePreset::kOutdoor);
  EXPECT_EQ(options.max_translation, 1.5);
  EXPECT_EQ(options.max_rotation_deg, 4.0);
  EXPECT_EQ(options.box_margin, 1.0);
  EXPECT_THROW(GenerateCandidates({}, options), InputError);
}

// dt and the margin are metres: Resolve turns them into scene units once.
TEST(CandidatePoolOptions, ResolveConvertsTheMetresToSceneUnits) {
  for (const CandidatePreset preset : {CandidatePreset::kIndoor, CandidatePreset::kOutdoor}) {
    CandidatePoolOptions pool;
    pool.preset = preset;
    const CandidateOptions metric = pool.Resolve(5);
    // A metric dataset's scale leaves the numbers exactly as they were.
    const CandidateOptions same = pool.Resolve(5, SceneScale{});
    EXPECT_EQ(same.max_translation, metric.max_translation);
    EXPECT_EQ(same.box_margin, metric.box_margin);
    SceneScale half;
    half.metres_per_unit = 0.5;
    half.source = ScaleSource::kStated;
    const CandidateOptions units = pool.Resolve(5, half);
    EXPECT_DOUBLE_EQ(units.max_translation, 2.0 * metric.max_translation);
    EXPECT_DOUBLE_EQ(units.box_margin, 2.0 * metric.box_margin);
    EXPECT_EQ(units.max_rotation_deg, metric.max_rotation_deg);  // degrees stay degrees
    EXPECT_EQ(units.seed, 5u);
  }
  // Explicit metres are converted too.
  CandidatePoolOptions pool;
  pool.max_translation = 0.05;
  pool.box_margin = 0.0;
  SceneScale tenth;
  tenth.metres_per_unit = 0.1;
  EXPECT_DOUBLE_EQ(pool.Resolve(0, tenth).max_translation, 0.5);
  EXPECT_EQ(pool.Resolve(0, tenth).box_margin, 0.0);
  // Bad metres are named as metres, before the conversion.
  pool.max_translation = -0.1;
  EXPECT_THROW(pool.Resolve(0, tenth), InputError);
}

// A scene in units of 0.5 m draws the metric scene's pool scaled by 2.
TEST(CandidatePoolOptions, ASceneInHalfMetreUnitsDrawsTheMetricPoolTimesTwo) {
  const std::vector<Pose> metres = Trajectory(40);
  std::vector<Pose> units = metres;
  for (Pose& pose : units) pose.translation *= 2.0;
  SceneScale half;
  half.metres_per_unit = 0.5;
  CandidatePoolOptions pool;
  pool.pool_size = 400;
  const auto a = GenerateCandidates(metres, pool.Resolve(9));
  const auto b = GenerateCandidates(units, pool.Resolve(9, half));
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_LT((2.0 * a[i].world_from_cam.translation - b[i].world_from_cam.translation).norm(),
              1e-12);
    EXPECT_LT(a[i].world_from_cam.rotation.angularDistance(b[i].world_from_cam.rotation), 1e-12);
  }
}

TEST(CandidatePreset, TypicalExtents) {
  EXPECT_EQ(TypicalExtentMetres(CandidatePreset::kIndoor), kIndoorTypicalExtentM);
  EXPECT_EQ(TypicalExtentMetres(CandidatePreset::kOutdoor), kOutdoorTypicalExtentM);
}

}  // namespace
}  // namespace posecompass
