#include "posecompass/ranking/pose_index.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "posecompass/io/dataset.h"
#include "posecompass/synth/trajectory.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

std::vector<Pose> RandomPoses(size_t n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  std::vector<Pose> poses(n);
  for (Pose& pose : poses) {
    pose.rotation =
        Eigen::Quaterniond(normal(rng), normal(rng), normal(rng), normal(rng)).normalized();
    pose.translation = Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
  }
  return poses;
}

void ExpectSameAsBruteForce(const std::vector<Pose>& training,
                            const std::vector<Pose>& queries,
                            size_t k,
                            double lambda) {
  const double sigma_t = ComputeSigmaT(training);
  const PoseIndex index(training, sigma_t, lambda);
  for (size_t q = 0; q < queries.size(); ++q) {
    const auto fast = index.Nearest(queries[q], k);
    const auto slow = BruteForceNearest(training, queries[q], k, sigma_t, lambda);
    ASSERT_EQ(fast.size(), slow.size());
    for (size_t i = 0; i < fast.size(); ++i) {
      ASSERT_EQ(fast[i].index, slow[i].index) << "query " << q << " rank " << i;
      ASSERT_EQ(fast[i].distance, slow[i].distance);
    }
  }
}

TEST(PoseIndex, MatchesBruteForceOnRandomPoses) {
  const auto training = RandomPoses(2000, 1);
  const auto queries = RandomPoses(300, 2);
  for (size_t k : {1, 5, 32}) {
    for (double lambda : {0.0, 1.0, 10.0}) ExpectSameAsBruteForce(training, queries, k, lambda);
  }
}

TEST(PoseIndex, MatchesBruteForceOnATrajectory) {
  TrajectoryOptions options;
  options.frames = 3000;
  const auto training = GenerateHandheldTrajectory(options);
  options.seed = 1;
  options.frames = 300;
  const auto queries = GenerateHandheldTrajectory(options);
  ExpectSameAsBruteForce(training, queries, 32, 1.0);
  ExpectSameAsBruteForce(training, training, 8, 1.0);  // queries on the training poses
}

TEST(PoseIndex, TiesGoToTheLowerIndexAndExcludeWorks) {
  std::vector<Pose> training(6);
  for (size_t i = 0; i < training.size(); ++i)
    training[i].translation = Eigen::Vector3d(i % 2, 0, 0);
  // Poses 0, 2, 4 coincide at x = 0, poses 1, 3, 5 at x = 1.
  const PoseIndex index(training, 1.0, 1.0);
  const auto nearest = index.Nearest(Pose::Identity(), 4);
  ASSERT_EQ(nearest.size(), 4u);
  EXPECT_EQ(nearest[0].index, 0u);
  EXPECT_EQ(nearest[1].index, 2u);
  EXPECT_EQ(nearest[2].index, 4u);
  EXPECT_EQ(nearest[3].index, 1u);
  const auto excluded = index.Nearest(Pose::Identity(), 2, 0);
  EXPECT_EQ(excluded[0].index, 2u);
  EXPECT_EQ(excluded[1].index, 4u);
  EXPECT_EQ(index.Nearest(Pose::Identity(), 100).size(), 6u);  // k clipped
  EXPECT_EQ(index.Nearest(Pose::Identity(), 100, 3).size(), 5u);
}

TEST(PoseIndex, QuaternionSignDoesNotMatter) {
  auto training = RandomPoses(500, 3);
  auto flipped = training;
  for (Pose& pose : flipped) pose.rotation.coeffs() *= -1.0;
  const auto queries = RandomPoses(50, 4);
  const PoseIndex a(training, 1.0, 1.0);
  const PoseIndex b(flipped, 1.0, 1.0);
  for (const Pose& query : queries) {
    const auto x = a.Nearest(query, 10);
    const auto y = b.Nearest(query, 10);
    for (size_t i = 0; i < x.size(); ++i) EXPECT_EQ(x[i].index, y[i].index);
  }
}

TEST(PoseIndex, MatchesBruteForceOnRealTrajectories) {
  const fs::path data = POSECOMPASS_SHARED_DATA;
  const fs::path heads = data / "7scenes" / "heads";
  const fs::path shop = data / "cambridge" / "ShopFacade";
  if (!fs::exists(heads) || !fs::exists(shop)) GTEST_SKIP() << "shared data absent: " << data;
  for (const fs::path& root : {heads, shop}) {
    const auto train = ReadDataset(root).Poses();
    const auto test = ReadDataset(root, {DatasetFormat::kAuto, Split::kTest}).Poses();
    ExpectSameAsBruteForce(train, test, 32, 1.0);
  }
}

}  // namespace
}  // namespace posecompass
