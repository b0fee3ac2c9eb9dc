// A small generated 7-Scenes dataset with its own 3DGS scene, for tests of the
// pipeline and of `posecompass run`: a textured box room, a hand-held training
// path and a nearby test path, colour frames rendered from the splat, and
// simulated zero-shot predictions.
#pragma once

#include <cstdint>
#include <filesystem>

#include "posecompass/geometry/camera.h"
#include "posecompass/scene/gaussians.h"

namespace posecompass {

struct SyntheticDatasetOptions {
  int train_frames = 30;  // frames of seq-01 (the training split)
  int test_frames = 10;   // frames of seq-02 (the test split)
  int width = 64;         // image size, pixels
  int height = 48;
  double spacing = 0.06;  // distance between Gaussian centres on the room's surfaces, metres
  uint64_t seed = 0;
};

struct SyntheticDatasetFiles {
  std::filesystem::path dataset;            // 7-Scenes folder (TrainSplit.txt, seq-01, seq-02)
  std::filesystem::path splat;              // scene.ply
  std::filesystem::path camera;             // camera.json
  std::filesystem::path train_predictions;  // pose CSV for the training frames
  std::filesystem::path test_predictions;   // pose CSV for the test frames
};

// The room NoiseRoom(seed) of synth/rooms.h (5 x 5 x 3 m, noise-textured
// walls, floor and ceiling) as flat Gaussians `spacing` metres apart.
GaussianScene SyntheticRoom(double spacing, uint64_t seed);

// The camera of the frames: fx = fy = 0.82 * width, centred principal point.
Intrinsics SyntheticCamera(int width, int height);

// Writes everything under `folder` (created).
SyntheticDatasetFiles WriteSyntheticSevenScenes(const std::filesystem::path& folder,
                                                const SyntheticDatasetOptions& options);

}  // namespace posecompass
