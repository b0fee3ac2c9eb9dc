// Which datasets are metric, and the SceneScale of a training dataset
// (DESIGN §3 "Units"): the one place every command and the pipeline take the
// scale from.
#pragma once

#include "posecompass/geometry/scene_scale.h"
#include "posecompass/io/dataset.h"

namespace posecompass {

// 7-Scenes, Cambridge and the pose CSV (what the demo and the pipeline's
// work folder write too) are metric; COLMAP (text and binary) and NeRF /
// nerfstudio poses are in arbitrary units. kAuto is not a format: false.
bool IsMetricFormat(DatasetFormat format);

// MakeSceneScale over the training dataset's poses, metric by its format.
SceneScale DatasetSceneScale(const Dataset& training, const SceneScaleOptions& options);

}  // namespace posecompass
