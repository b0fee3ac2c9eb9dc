// The suite fixture of the image regressor's tests (regressor_image_test,
// regressor_test): the toy room of toy_scene.h at 32x24 pixels, written once a
// suite into a temporary folder and read back, with a small model, short
// training runs and the first training frames.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "posecompass/regressor/common/dataset_images.h"
#include "posecompass/regressor/common/regressor_options.h"
#include "posecompass/regressor/common/toy_scene.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {

class ToyDatasetTest : public ::testing::Test {
 protected:
  static constexpr int kWidth = 32;  // image and network input size, pixels
  static constexpr int kHeight = 24;

  // A suite's SetUpTestSuite: writes the toy dataset (ToySceneOptions'
  // frames, kWidth x kHeight) into a temporary folder labelled `label` and
  // reads its train and test frames.
  static void WriteToyFrames(const std::string& label) {
    folder_ = new TempFolder(label);
    ToySceneOptions options;
    options.width = kWidth;
    options.height = kHeight;
    WriteToyDataset(folder_->path(), options);
    train_ = new DatasetImages(LoadDatasetImages(*folder_ / "train", {}, kWidth, kHeight));
    test_ = new DatasetImages(LoadDatasetImages(*folder_ / "test", {}, kWidth, kHeight));
  }
  static void TearDownTestSuite() {
    delete train_;
    delete test_;
    delete folder_;
    train_ = test_ = nullptr;
    folder_ = nullptr;
  }

  // The built-in backbone at kWidth x kHeight, otherwise the defaults.
  static ModelOptions SmallModel() {
    ModelOptions options;
    options.input_width = kWidth;
    options.input_height = kHeight;
    return options;
  }
  // `epochs` epochs from `seed` on one thread (the suites run beside other tests).
  static TrainOptions Training(int epochs, std::uint64_t seed = 7) {
    TrainOptions options;
    options.epochs = epochs;
    options.seed = seed;
    options.threads = 1;
    return options;
  }
  // The first `count` training images and poses.
  static std::pair<ImageCache, std::vector<Pose>> FirstTraining(int count) {
    std::vector<int> indices;
    for (int i = 0; i < count; ++i) indices.push_back(i);
    return {train_->images.Subset(indices),
            std::vector<Pose>(train_->poses.begin(), train_->poses.begin() + count)};
  }

  inline static TempFolder* folder_ = nullptr;
  inline static DatasetImages* train_ = nullptr;
  inline static DatasetImages* test_ = nullptr;
};

}  // namespace posecompass
