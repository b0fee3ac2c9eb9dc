// Out-of-fold predictions of the image regressor: each frame predicted by a
// model that never saw it (the ranking's zero-shot difficulty, DESIGN §7).
#pragma once

#include <vector>

#include "posecompass/geometry/pose.h"
#include "posecompass/regressor/common/image_cache.h"
#include "posecompass/regressor/common/regressor_options.h"

namespace posecompass {

// Out-of-fold predictions (see OutOfFoldOptions): for each fold a model is
// created and trained on the other folds with `model` and `train`, then
// predicts the fold's frames. Returns one pose per image.
std::vector<Pose> PredictOutOfFold(const ImageCache& images,
                                   const std::vector<Pose>& poses,
                                   const ModelOptions& model,
                                   const TrainOptions& train,
                                   const OutOfFoldOptions& folds);

// The fold of each of `count` frames (block b = i / block_size goes to fold b % folds,
// with the block shrunk to ceil(count / folds) when that is smaller).
std::vector<int> AssignFolds(int count, const OutOfFoldOptions& folds);

}  // namespace posecompass
