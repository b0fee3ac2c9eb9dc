// Pinhole intrinsics. Pixel centres sit at integer + 0.5: u = fx * x / z + cx.
#pragma once

#include <string>

namespace posecompass {

struct Intrinsics {
  double fx = 0.0;  // focal length, pixels
  double fy = 0.0;
  double cx = 0.0;  // principal point, pixels (pixel (0,0) covers [0,1)x[0,1))
  double cy = 0.0;
  int width = 0;  // image size, pixels
  int height = 0;

  // Throws InputError naming `where` unless sizes and focal lengths are positive and finite.
  void Check(const std::string& where) const;
  // All four parameters scaled by s = width / this->width; height = round(height * s).
  Intrinsics ScaledToWidth(int new_width) const;
  // All four parameters and both sizes scaled by `scale` (sizes rounded).
  Intrinsics Scaled(double scale) const;
  // An explicit size: fx, cx scaled by W/width, fy, cy by H/height.
  Intrinsics Resized(int new_width, int new_height) const;
};

// An image width or height read from a file as a number, truncated to int;
// throws InputError naming `where` if it is NaN or beyond int's range (the
// sign is left to Intrinsics::Check).
int ImageSizeFromNumber(double value, const std::string& where);

// The 7-Scenes default camera: fx = fy = 525, cx = 320, cy = 240, 640x480.
Intrinsics SevenScenesIntrinsics();

}  // namespace posecompass
