// Out-of-fold predictions; plain C++ over PoseRegressor.
#include "posecompass/regressor/out_of_fold.h"

#include <spdlog/spdlog.h>

#include <algorithm>

#include "posecompass/regressor/image/pose_regressor.h"
#include "posecompass/util/error.h"

namespace posecompass {

std::vector<int> AssignFolds(int count, const OutOfFoldOptions& folds) {
  folds.Check();
  PC_CHECK_INPUT(count >= folds.folds,
                 "out-of-fold with {} folds needs at least {} frames, got {}",
                 folds.folds,
                 folds.folds,
                 count);
  const int block = std::min(folds.block_size, (count + folds.folds - 1) / folds.folds);
  std::vector<int> fold(static_cast<size_t>(count));
  for (int i = 0; i < count; ++i) fold[static_cast<size_t>(i)] = (i / block) % folds.folds;
  return fold;
}

std::vector<Pose> PredictOutOfFold(const ImageCache& images,
                                   const std::vector<Pose>& poses,
                                   const ModelOptions& model,
                                   const TrainOptions& train,
                                   const OutOfFoldOptions& folds) {
  PC_CHECK_INPUT(
      images.size() == poses.size(), "{} images but {} poses", images.size(), poses.size());
  const std::vector<int> fold = AssignFolds(static_cast<int>(poses.size()), folds);
  std::vector<Pose> predictions(poses.size());
  for (int f = 0; f < folds.folds; ++f) {
    std::vector<int> train_indices;
    std::vector<int> held_out;
    for (size_t i = 0; i < poses.size(); ++i)
      (fold[i] == f ? held_out : train_indices).push_back(static_cast<int>(i));
    spdlog::info("out-of-fold {}/{}: training on {} frames, predicting {}",
                 f + 1,
                 folds.folds,
                 train_indices.size(),
                 held_out.size());
    std::vector<Pose> train_poses;
    for (const int i : train_indices) train_poses.push_back(poses[static_cast<size_t>(i)]);
    PoseRegressor regressor = PoseRegressor::Create(model, train_poses, train.seed);
    regressor.Train(images.Subset(train_indices), train_poses, train);
    const std::vector<Pose> predicted = regressor.Predict(images.Subset(held_out), train.threads);
    for (size_t k = 0; k < held_out.size(); ++k)
      predictions[static_cast<size_t>(held_out[k])] = predicted[k];
  }
  return predictions;
}

}  // namespace posecompass
