// What both regressor kinds report of a training call, and the mean pose
// their normalisations start from.
#pragma once

#include <vector>

#include "posecompass/geometry/pose.h"

namespace posecompass {

// Loss of one epoch (means over its batches).
struct EpochSummary {
  int epoch = 0;                  // 1-based
  double loss = 0.0;              // translation + rotation
  double translation_loss = 0.0;  // L1 of the normalised translation, summed over 3 axes
  double rotation_loss = 0.0;     // L1 summed over the 9 matrix entries
  double seconds = 0.0;
};

struct TrainSummary {
  std::vector<EpochSummary> epochs;
  long long images = 0;          // images seen in all epochs
  double seconds = 0.0;          // the whole call
  double feature_seconds = 0.0;  // of which computing the cached features (head-only, no jitter)
  double ImagesPerSecond() const { return seconds > 0 ? images / seconds : 0.0; }
};

// The chordal mean pose: the mean centre and the normalised sum of the
// sign-aligned quaternions (the rotation a constant predictor would output).
Pose MeanPose(const std::vector<Pose>& poses);

}  // namespace posecompass
