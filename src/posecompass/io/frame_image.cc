#include "posecompass/io/frame_image.h"

#include "posecompass/image/image_io.h"
#include "posecompass/image/undistort.h"

namespace posecompass {

Image ReadFrameImage(const Dataset& dataset, const Frame& frame) {
  Image image = ReadImage(frame.image_path);
  if (!dataset.distortion || dataset.distortion->IsZero() || !dataset.intrinsics) return image;
  Intrinsics camera = *dataset.intrinsics;
  if (camera.width != image.width || camera.height != image.height) {
    camera = camera.Resized(image.width, image.height);
  }
  return UndistortImage(image, camera, *dataset.distortion);
}

}  // namespace posecompass
