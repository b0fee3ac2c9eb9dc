// Pinhole intrinsics (pixel centres at integer + 0.5: u = fx * x / z + cx) and
// the lens distortion of a real capture.
#pragma once

#include <Eigen/Core>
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

// Lens distortion, OpenCV's model (COLMAP's OPENCV; RADIAL and SIMPLE_RADIAL
// are its special cases), on normalised coordinates (x, y) = (X / Z, Y / Z):
//   r2 = x^2 + y^2,  radial = 1 + k1 r2 + k2 r2^2 + k3 r2^3,
//   x_d = x radial + 2 p1 x y + p2 (r2 + 2 x^2),
//   y_d = y radial + p1 (r2 + 2 y^2) + 2 p2 x y.
// The distorted pixel is then u = fx x_d + cx, v = fy y_d + cy.
struct Distortion {
  double k1 = 0.0;  // radial coefficients (dimensionless)
  double k2 = 0.0;
  double p1 = 0.0;  // tangential coefficients
  double p2 = 0.0;
  double k3 = 0.0;

  // True when every coefficient is 0 (the pinhole camera).
  bool IsZero() const;
  // Throws InputError naming `where` unless every coefficient is finite.
  void Check(const std::string& where) const;
  // (x_d, y_d) of the undistorted normalised point `undistorted`.
  Eigen::Vector2d Distort(const Eigen::Vector2d& undistorted) const;
};

// An image width or height read from a file as a number, truncated to int;
// throws InputError naming `where` if it is NaN or beyond int's range (the
// sign is left to Intrinsics::Check).
int ImageSizeFromNumber(double value, const std::string& where);

// The 7-Scenes default camera: fx = fy = 525, cx = 320, cy = 240, 640x480.
Intrinsics SevenScenesIntrinsics();

}  // namespace posecompass
