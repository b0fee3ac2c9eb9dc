// What reconstruction starts from: a dataset's frames as training views, and
// the initial points (`--init auto|points|depth|random`).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "posecompass/io/dataset.h"
#include "posecompass/reconstruct/trainer.h"

namespace posecompass {

// Every frame of `dataset` read with ReadFrameImage (undistorted), resized
// (area average) to `width` x the aspect-preserving height, gray made RGB;
// the camera is the dataset's intrinsics scaled to that size. width 0 keeps
// the images' size. Throws InputError when the dataset has no intrinsics, a
// frame's image is missing or its size differs from the first one's.
TrainingViews LoadTrainingViews(const Dataset& dataset, int width);

enum class InitMode { kAuto, kPoints, kDepth, kRandom };
// "auto", "points", "depth", "random"; throws InputError naming `where` otherwise.
InitMode ParseInitMode(std::string_view name, std::string_view where = "--init");
std::string_view InitModeName(InitMode mode);

// COLMAP's sparse points (points3D.txt beside images.txt, points3D.bin
// beside images.bin), with their colours; empty when the dataset has none.
// Throws InputError naming the file and line (or byte) for a malformed row.
InitialPoints ReadColmapPoints(const Dataset& dataset);

// Points back-projected from registered depth: for 7-Scenes, each frame's
// frame-XXXXXX.depth.png (16-bit millimetres, 0 and 65535 invalid), taken as
// registered to the colour camera, on a pixel grid chosen so that about
// `count` points come out in all, coloured from the training image. Empty
// when the frames have no depth files.
InitialPoints DepthPoints(const Dataset& dataset, const TrainingViews& views, int count);

struct InitOptions {
  InitMode mode = InitMode::kAuto;
  int random_points = 50000;  // random: points drawn; depth: about this many
  // random: view depths between these multiples of the scene extent.
  double random_near = 0.05;
  double random_far = 2.0;
  std::uint64_t seed = 0;
};

// The initial points for `options.mode`: auto takes COLMAP points when
// present, else registered depth, else random points in the training frusta
// (as random, with one warning). points and depth are InputErrors without
// their source. Writes what was chosen to *description (for the log).
InitialPoints ChooseInitialPoints(const Dataset& dataset,
                                  const TrainingViews& views,
                                  const InitOptions& options,
                                  std::string* description);

}  // namespace posecompass
