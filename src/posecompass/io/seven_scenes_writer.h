// Writes a 7-Scenes scene folder (DESIGN §3): TrainSplit.txt / TestSplit.txt
// listing `sequenceN`, and seq-XX/frame-XXXXXX.{pose.txt,color.png}.
#pragma once

#include <filesystem>
#include <functional>
#include <vector>

#include "posecompass/geometry/pose.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"

namespace posecompass {

// One sequence of the folder: sequence k (0-based) is written as seq-<k+1>,
// two digits, and listed as `sequence<k+1>` in its split's file.
struct SevenScenesSequence {
  Split split = Split::kTrain;  // which split file lists it
  std::vector<Pose> poses;      // world_from_cam, OpenCV axes, one per frame
};

// Writes the colour image of frame `frame` of sequence `sequence` to `path`
// (a PNG), e.g. by rendering or copying it.
using WriteColourImage =
    std::function<void(size_t sequence, size_t frame, const std::filesystem::path& path)>;

// Writes `folder` (created) and returns one table per sequence: the frame
// names as DESIGN §3 gives them ("seq-01/frame-000000.color.png") and poses.
// Frames are written sequence by sequence, each pose file (PoseMatrixText)
// before its image. Both split files are always written (empty when no
// sequence belongs to that split).
std::vector<PoseTable> WriteSevenScenesFolder(const std::filesystem::path& folder,
                                              const std::vector<SevenScenesSequence>& sequences,
                                              const WriteColourImage& write_colour);

}  // namespace posecompass
