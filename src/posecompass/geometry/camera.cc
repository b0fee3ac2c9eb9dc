#include "posecompass/geometry/camera.h"

#include <cmath>

#include "posecompass/util/error.h"

namespace posecompass {

void Intrinsics::Check(const std::string& where) const {
  PC_CHECK_INPUT(
      width > 0 && height > 0, "{}: image size {}x{} must be positive", where, width, height);
  PC_CHECK_INPUT(std::isfinite(fx) && std::isfinite(fy) && fx > 0 && fy > 0,
                 "{}: focal lengths fx={} fy={} must be positive",
                 where,
                 fx,
                 fy);
  PC_CHECK_INPUT(
      std::isfinite(cx) && std::isfinite(cy), "{}: principal point is not finite", where);
}

bool Distortion::IsZero() const {
  return k1 == 0.0 && k2 == 0.0 && p1 == 0.0 && p2 == 0.0 && k3 == 0.0;
}

void Distortion::Check(const std::string& where) const {
  PC_CHECK_INPUT(std::isfinite(k1) && std::isfinite(k2) && std::isfinite(p1) && std::isfinite(p2) &&
                     std::isfinite(k3),
                 "{}: distortion coefficients k1={} k2={} p1={} p2={} k3={} must be finite",
                 where,
                 k1,
                 k2,
                 p1,
                 p2,
                 k3);
}

Eigen::Vector2d Distortion::Distort(const Eigen::Vector2d& undistorted) const {
  const double x = undistorted.x();
  const double y = undistorted.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  return {x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
          y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y};
}

Intrinsics Intrinsics::ScaledToWidth(int new_width) const {
  const double s = static_cast<double>(new_width) / width;
  Intrinsics scaled = *this;
  scaled.fx *= s;
  scaled.fy *= s;
  scaled.cx *= s;
  scaled.cy *= s;
  scaled.width = new_width;
  scaled.height = static_cast<int>(std::lround(height * s));
  return scaled;
}

Intrinsics Intrinsics::Scaled(double scale) const {
  Intrinsics scaled = *this;
  scaled.fx *= scale;
  scaled.fy *= scale;
  scaled.cx *= scale;
  scaled.cy *= scale;
  scaled.width = static_cast<int>(std::lround(width * scale));
  scaled.height = static_cast<int>(std::lround(height * scale));
  return scaled;
}

Intrinsics Intrinsics::Resized(int new_width, int new_height) const {
  const double sx = static_cast<double>(new_width) / width;
  const double sy = static_cast<double>(new_height) / height;
  Intrinsics resized = *this;
  resized.fx *= sx;
  resized.cx *= sx;
  resized.fy *= sy;
  resized.cy *= sy;
  resized.width = new_width;
  resized.height = new_height;
  return resized;
}

int ImageSizeFromNumber(double value, const std::string& where) {
  // Exactly the doubles whose truncation fits in int; NaN fails both tests.
  PC_CHECK_INPUT(value > -2147483649.0 && value < 2147483648.0,
                 "{}: image size {} is out of range",
                 where,
                 value);
  return static_cast<int>(value);
}

Intrinsics SevenScenesIntrinsics() { return Intrinsics{525.0, 525.0, 320.0, 240.0, 640, 480}; }

}  // namespace posecompass
