#include "posecompass/synth/texture.h"

#include <cmath>

#include "posecompass/util/random.h"

namespace posecompass {

using Eigen::Vector3f;

double ValueNoise(double x, double y, uint64_t seed) {
  const double fx = std::floor(x);
  const double fy = std::floor(y);
  const auto lattice = [seed](long long i, long long j) {
    return static_cast<double>(MixBits(seed ^ MixBits(static_cast<uint64_t>(i) * 73856093ULL ^
                                                      static_cast<uint64_t>(j) * 19349663ULL)) >>
                               11) *
           0x1.0p-53;
  };
  const auto i = static_cast<long long>(fx);
  const auto j = static_cast<long long>(fy);
  const double tx = x - fx;
  const double ty = y - fy;
  const double sx = tx * tx * (3 - 2 * tx);
  const double sy = ty * ty * (3 - 2 * ty);
  const double top = lattice(i, j) * (1 - sx) + lattice(i + 1, j) * sx;
  const double bottom = lattice(i, j + 1) * (1 - sx) + lattice(i + 1, j + 1) * sx;
  return top * (1 - sy) + bottom * sy;
}

Texture NoiseTexture(const Vector3f& base_color, double feature_size, uint64_t seed) {
  return [base_color, feature_size, seed](const SurfacePoint& point) {
    double value = 0.0;
    double amplitude = 0.5;
    double frequency = 1.0 / feature_size;
    for (int octave = 0; octave < 4; ++octave) {
      value += amplitude * ValueNoise(point.u * frequency, point.v * frequency, seed + octave);
      amplitude *= 0.5;
      frequency *= 2.0;
    }
    const float shade = static_cast<float>(0.35 + 0.9 * value / 0.9375);  // ~[0.35, 1.25]
    return Vector3f((base_color * shade).cwiseMin(1.0f)).cast<double>().eval();
  };
}

Texture UniformTexture(const Vector3f& color) {
  const Eigen::Vector3d value = color.cast<double>();
  return [value](const SurfacePoint&) { return value; };
}

Texture TileTexture(const Vector3f& a, const Vector3f& b, double size) {
  return [a, b, size](const SurfacePoint& point) -> Eigen::Vector3d {
    const double u = point.u;
    const double v = point.v;
    const double fu = u / size - std::floor(u / size);
    const double fv = v / size - std::floor(v / size);
    if (fu < 0.06 || fv < 0.06) return (0.35f * a).cast<double>();
    const long long parity = static_cast<long long>(std::floor(u / size) + std::floor(v / size));
    return (parity % 2 == 0 ? a : b).cast<double>();
  };
}

Texture StripeTexture(const Vector3f& a, const Vector3f& b, double period) {
  return [a, b, period](const SurfacePoint& point) -> Eigen::Vector3d {
    const double u = point.u;
    return (u / period - std::floor(u / period) < 0.5 ? a : b).cast<double>();
  };
}

}  // namespace posecompass
