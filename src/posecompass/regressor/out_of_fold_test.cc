// The out-of-fold predictions and their fold assignment.
#include "posecompass/regressor/out_of_fold.h"

#include <gtest/gtest.h>

#include <utility>
#include <vector>

#include "posecompass/regressor/common/dataset_images.h"
#include "posecompass/regressor/common/toy_scene.h"
#include "posecompass/util/error.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

constexpr int kWidth = 32;
constexpr int kHeight = 24;

class OutOfFoldTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    folder_ = new TempFolder("out_of_fold_test");
    ToySceneOptions options;
    options.width = kWidth;
    options.height = kHeight;
    WriteToyDataset(folder_->path(), options);
    train_ = new DatasetImages(LoadDatasetImages(*folder_ / "train", {}, kWidth, kHeight));
  }
  static void TearDownTestSuite() {
    delete train_;
    delete folder_;
  }

  static ModelOptions SmallModel() {
    ModelOptions options;
    options.input_width = kWidth;
    options.input_height = kHeight;
    return options;
  }
  static TrainOptions Training(int epochs) {
    TrainOptions options;
    options.epochs = epochs;
    options.seed = 7;
    options.threads = 1;  // the suite runs beside other tests
    return options;
  }
  // The first `count` training images and poses.
  static std::pair<ImageCache, std::vector<Pose>> FirstTraining(int count) {
    std::vector<int> indices;
    for (int i = 0; i < count; ++i) indices.push_back(i);
    return {train_->images.Subset(indices),
            std::vector<Pose>(train_->poses.begin(), train_->poses.begin() + count)};
  }

  static TempFolder* folder_;
  static DatasetImages* train_;
};

TempFolder* OutOfFoldTest::folder_ = nullptr;
DatasetImages* OutOfFoldTest::train_ = nullptr;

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
