// Undistortion of a real capture into the pinhole image the renderer would
// draw with the same intrinsics (DESIGN §3: every command sees pinhole images).
#pragma once

#include "posecompass/geometry/camera.h"
#include "posecompass/image/image.h"

namespace posecompass {

// The pinhole image, of the same size and intrinsics, of `distorted`: an image
// taken with `camera` (fx, fy, cx, cy at the image's size; its width and
// height are not used) through a lens with `distortion`. Each output pixel
// centre (u, v) = (i + 0.5, j + 0.5) is normalised with the intrinsics,
// distorted by the forward model and mapped back to the distorted image, which
// is sampled bilinearly (edge pixels repeated within the image's area; points
// outside it are 0). Zero distortion returns `distorted` unchanged.
Image UndistortImage(const Image& distorted,
                     const Intrinsics& camera,
                     const Distortion& distortion);

}  // namespace posecompass
