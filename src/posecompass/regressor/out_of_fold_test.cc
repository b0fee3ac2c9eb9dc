// The out-of-fold predictions and their fold assignment.
#include "posecompass/regressor/out_of_fold.h"

#include <gtest/gtest.h>

#include <utility>
#include <vector>

#include "posecompass/regressor/common/toy_dataset_test_util.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

class OutOfFoldTest : public ToyDatasetTest {
 protected:
  static void SetUpTestSuite() { WriteToyFrames("out_of_fold_test"); }
};

TEST(AssignFoldsTest, BlocksOfConsecutiveFramesGoRoundRobin) {
  OutOfFoldOptions options;
  options.folds = 3;
  options.block_size = 4;
  const std::vector<int> fold = AssignFolds(26, options);
  ASSERT_EQ(fold.size(), 26u);
  for (int i = 0; i < 26; ++i) EXPECT_EQ(fold[static_cast<size_t>(i)], (i / 4) % 3) << i;
  // A block larger than n / folds shrinks so every fold gets frames.
  options.block_size = 100;
  const std::vector<int> shrunk = AssignFolds(9, options);
  EXPECT_EQ(shrunk, (std::vector<int>{0, 0, 0, 1, 1, 1, 2, 2, 2}));
  EXPECT_THROW(AssignFolds(2, options), InputError);
  options.folds = 1;
  EXPECT_THROW(AssignFolds(10, options), InputError);
}

TEST_F(OutOfFoldTest, OutOfFoldPredictsEveryFrameFromTheOtherFolds) {
  const auto [images, poses] = FirstTraining(40);
  OutOfFoldOptions folds;
  folds.folds = 2;
  folds.block_size = 10;
  const std::vector<Pose> predicted =
      PredictOutOfFold(images, poses, SmallModel(), Training(1), folds);
  ASSERT_EQ(predicted.size(), poses.size());
  for (const Pose& pose : predicted) {
    EXPECT_TRUE(pose.translation.allFinite());
    EXPECT_NEAR(pose.rotation.norm(), 1.0, 1e-9);
  }
}

}  // namespace
}  // namespace posecompass
