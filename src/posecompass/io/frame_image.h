// The one way a dataset frame's image is read: PNG or JPEG, undistorted to the
// dataset's pinhole camera (DESIGN §3).
#pragma once

#include "posecompass/image/image.h"
#include "posecompass/io/dataset.h"

namespace posecompass {

// The image of `frame` (one of `dataset`'s frames) as the pinhole camera
// `dataset.intrinsics` sees it: ReadImage of its file, then, when the dataset
// has a distortion, UndistortImage with the intrinsics scaled to the image's
// size (the coefficients act on normalised coordinates, so they hold at any
// scale). Throws InputError naming the file if it does not decode.
Image ReadFrameImage(const Dataset& dataset, const Frame& frame);

}  // namespace posecompass
