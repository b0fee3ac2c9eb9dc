#include "posecompass/io/scene_units.h"

namespace posecompass {

bool IsMetricFormat(DatasetFormat format) {
  switch (format) {
    case DatasetFormat::kSevenScenes:
    case DatasetFormat::kCambridge:
    case DatasetFormat::kPoseCsv:
      return true;
    case DatasetFormat::kColmap:
    case DatasetFormat::kNerf:
    case DatasetFormat::kAuto:
      return false;
  }
  return false;
}

SceneScale DatasetSceneScale(const Dataset& training, const SceneScaleOptions& options) {
  return MakeSceneScale(training.Poses(), IsMetricFormat(training.format), options);
}

}  // namespace posecompass
