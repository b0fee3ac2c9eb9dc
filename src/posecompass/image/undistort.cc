// Written by hand rather than with OpenCV's cv::undistort / cv::remap: OpenCV
// is linked by the pnp module only, and this is one bilinear remap.
#include "posecompass/image/undistort.h"

#include <algorithm>
#include <cmath>

#include "posecompass/util/error.h"

namespace posecompass {

Image UndistortImage(const Image& distorted,
                     const Intrinsics& camera,
                     const Distortion& distortion) {
  if (distortion.IsZero()) return distorted;
  PC_ASSERT(camera.fx > 0 && camera.fy > 0, "undistortion needs positive focal lengths");
  const int width = distorted.width;
  const int height = distorted.height;
  const int channels = distorted.channels;
  Image pinhole(width, height, channels);
  for (int j = 0; j < height; ++j) {
    for (int i = 0; i < width; ++i) {
      const Eigen::Vector2d normalised((i + 0.5 - camera.cx) / camera.fx,
                                       (j + 0.5 - camera.cy) / camera.fy);
      const Eigen::Vector2d bent = distortion.Distort(normalised);
      const double u = camera.fx * bent.x() + camera.cx;  // continuous, pixel (0,0) covers [0,1)^2
      const double v = camera.fy * bent.y() + camera.cy;
      if (!(u >= 0.0 && u <= width && v >= 0.0 && v <= height)) continue;  // outside: 0 (NaN too)
      // Bilinear between the four nearest pixel centres, edge pixels repeated.
      const double x = u - 0.5;
      const double y = v - 0.5;
      const int x0 = static_cast<int>(std::floor(x));
      const int y0 = static_cast<int>(std::floor(y));
      const double tx = x - x0;
      const double ty = y - y0;
      const int xa = std::clamp(x0, 0, width - 1);
      const int xb = std::clamp(x0 + 1, 0, width - 1);
      const int ya = std::clamp(y0, 0, height - 1);
      const int yb = std::clamp(y0 + 1, 0, height - 1);
      for (int c = 0; c < channels; ++c) {
        const double top = (1.0 - tx) * distorted.at(xa, ya, c) + tx * distorted.at(xb, ya, c);
        const double bottom = (1.0 - tx) * distorted.at(xa, yb, c) + tx * distorted.at(xb, yb, c);
        pinhole.at(i, j, c) = static_cast<float>((1.0 - ty) * top + ty * bottom);
      }
    }
  }
  return pinhole;
}

}  // namespace posecompass
