// A procedural "colour-coded room" for tests and benchmarks of the regressor
// and the alignment: every image is ray cast analytically (no renderer), each
// pixel's colour a smooth function of the wall point it sees, so the pose can
// be learnt from the image.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/image/image.h"

namespace posecompass {

struct ToySceneOptions {
  int frames = 240;    // poses along the trajectory (train and test together)
  int test_every = 4;  // frame i is a test frame when i % test_every == test_every / 2
  int width = 32;      // image size, pixels
  int height = 24;
  // Per-channel gain and offset applied to every rendered colour (a colour cast).
  double gain[3] = {1.0, 1.0, 1.0};
  double offset[3] = {0.0, 0.0, 0.0};
};

// The camera of the toy images: fx = fy = 0.9 * width, centred principal point.
Intrinsics ToyCamera(int width, int height);

// `count` poses on a smooth closed Lissajous path inside the room (centres within
// about 1.2 m of the origin, yaw within +/-0.7 rad, pitch within +/-0.2 rad).
std::vector<Pose> ToyTrajectory(int count);

// Ray casts the room (ColourCodedRoom of synth/rooms.h, the box
// [-4, 4] x [-3, 3] x [-4, 4] m) from a pose, with 2x2 samples per pixel.
// Values in [0, 1], 3 channels.
Image RenderToyView(const Pose& world_from_cam, const Intrinsics& camera);

// Writes `folder`/train and `folder`/test, each a render folder (poses.csv with
// an image column, images/<name>.png, camera.json) that io/dataset.h reads.
void WriteToyDataset(const std::filesystem::path& folder, const ToySceneOptions& options);

}  // namespace posecompass
