#include "posecompass/procedural/procedural_scene.h"

#include <cmath>
#include <algorithm>
#include <unordered_map>

#include "posecompass/util/random.h"

namespace posecompass {

namespace {

constexpr double kShC0 = 0.28209479177387814;

float Logit(double p) { return static_cast<float>(std::log(p / (1.0 - p))); }

// Smooth value noise: bilinear-smoothstep interpolation of hashed lattice values.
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

void SetColor(size_t i, const Eigen::Vector3f& rgb, GaussianScene* scene) {
  const size_t k = static_cast<size_t>(scene->sh_coefficients());
  for (size_t c = 0; c < 3; ++c) {
    scene->sh[(i * 3 + c) * k] = static_cast<float>((rgb[static_cast<int>(c)] - 0.5) / kShC0);
  }
}

Eigen::Vector3f GetColor(size_t i, const GaussianScene& scene) {
  const size_t k = static_cast<size_t>(scene.sh_coefficients());
  Eigen::Vector3f rgb;
  for (size_t c = 0; c < 3; ++c) {
    rgb[static_cast<int>(c)] = static_cast<float>(scene.sh[(i * 3 + c) * k] * kShC0 + 0.5);
  }
  return rgb;
}

Eigen::Vector3f Position(size_t i, const GaussianScene& scene) {
  return Eigen::Vector3f(scene.positions[3 * i], scene.positions[3 * i + 1],
                         scene.positions[3 * i + 2]);
}

// Keeps the Gaussians for which keep(i) is true, in order.
template <typename Keep>
void Filter(const Keep& keep, GaussianScene* scene) {
  const size_t k = static_cast<size_t>(scene->sh_coefficients());
  size_t out = 0;
  for (size_t i = 0; i < scene->size(); ++i) {
    if (!keep(i)) continue;
    for (int a = 0; a < 3; ++a) {
      scene->positions[3 * out + a] = scene->positions[3 * i + a];
      scene->log_scales[3 * out + a] = scene->log_scales[3 * i + a];
    }
    for (int a = 0; a < 4; ++a) scene->rotations[4 * out + a] = scene->rotations[4 * i + a];
    scene->opacity_logits[out] = scene->opacity_logits[i];
    for (size_t c = 0; c < 3 * k; ++c) scene->sh[out * 3 * k + c] = scene->sh[i * 3 * k + c];
    ++out;
  }
  scene->Resize(out);
}

}  // namespace

Texture NoiseTexture(const Eigen::Vector3f& base_color, double feature_size, uint64_t seed) {
  return [base_color, feature_size, seed](double u, double v) {
    double value = 0.0;
    double amplitude = 0.5;
    double frequency = 1.0 / feature_size;
    for (int octave = 0; octave < 4; ++octave) {
      value += amplitude * ValueNoise(u * frequency, v * frequency, seed + octave);
      amplitude *= 0.5;
      frequency *= 2.0;
    }
    const float shade = static_cast<float>(0.35 + 0.9 * value / 0.9375);  // ~[0.35, 1.25]
    return Eigen::Vector3f((base_color * shade).cwiseMin(1.0f));
  };
}

Texture UniformTexture(const Eigen::Vector3f& color) {
  return [color](double, double) { return color; };
}

void AddTexturedPatch(const PatchOptions& patch, const Texture& texture, GaussianScene* scene) {
  const int nu = std::max(1, static_cast<int>(std::lround(patch.width / patch.spacing)));
  const int nv = std::max(1, static_cast<int>(std::lround(patch.height / patch.spacing)));
  const Eigen::Vector3d normal = patch.u_axis.cross(patch.v_axis).normalized();
  Eigen::Matrix3d axes;
  axes << patch.u_axis.normalized(), patch.v_axis.normalized(), normal;
  const Eigen::Quaterniond rotation(axes);
  const float in_plane = static_cast<float>(std::log(0.6 * patch.spacing));
  const float across = static_cast<float>(std::log(patch.thickness * patch.spacing));
  size_t i = scene->size();
  scene->Resize(i + static_cast<size_t>(nu) * nv);
  for (int a = 0; a < nu; ++a) {
    for (int b = 0; b < nv; ++b, ++i) {
      const double u = (a + 0.5) * patch.spacing;
      const double v = (b + 0.5) * patch.spacing;
      const Eigen::Vector3d p = patch.origin + u * patch.u_axis + v * patch.v_axis;
      for (int c = 0; c < 3; ++c) scene->positions[3 * i + c] = static_cast<float>(p[c]);
      scene->log_scales[3 * i] = in_plane;
      scene->log_scales[3 * i + 1] = in_plane;
      scene->log_scales[3 * i + 2] = across;
      scene->rotations[4 * i] = static_cast<float>(rotation.w());
      scene->rotations[4 * i + 1] = static_cast<float>(rotation.x());
      scene->rotations[4 * i + 2] = static_cast<float>(rotation.y());
      scene->rotations[4 * i + 3] = static_cast<float>(rotation.z());
      scene->opacity_logits[i] = Logit(patch.opacity);
      const size_t k = static_cast<size_t>(scene->sh_coefficients());
      for (size_t c = 0; c < 3 * k; ++c) scene->sh[i * 3 * k + c] = 0.0f;
      SetColor(i, texture(u, v), scene);
    }
  }
}

void PunchHoles(const Region& where, double fraction, double hole_radius, uint64_t seed,
                GaussianScene* scene) {
  // Hole centres on a jittered grid of cell 2 * radius; a cell holds a hole
  // with probability `fraction`, so about that share of the region goes.
  const double cell = 2.0 * hole_radius;
  Filter(
      [&](size_t i) {
        const Eigen::Vector3f p = Position(i, *scene);
        if (!where(p)) return true;
        for (int dx = -1; dx <= 1; ++dx) {
          for (int dy = -1; dy <= 1; ++dy) {
            for (int dz = -1; dz <= 1; ++dz) {
              const long long cx = static_cast<long long>(std::floor(p.x() / cell)) + dx;
              const long long cy = static_cast<long long>(std::floor(p.y() / cell)) + dy;
              const long long cz = static_cast<long long>(std::floor(p.z() / cell)) + dz;
              CounterRng rng(seed, static_cast<uint64_t>(cx) * 1000003ULL + static_cast<uint64_t>(cy),
                             static_cast<uint64_t>(cz));
              if (rng.NextUniform() >= fraction) continue;
              const Eigen::Vector3d centre((cx + rng.NextUniform()) * cell,
                                           (cy + rng.NextUniform()) * cell,
                                           (cz + rng.NextUniform()) * cell);
              if ((p.cast<double>() - centre).norm() < 1.2 * hole_radius) return false;
            }
          }
        }
        return true;
      },
      scene);
}

void Blur(const Region& where, double factor, double radius, GaussianScene* scene) {
  // Each colour becomes the Gaussian-weighted mean (sigma = radius / 2) of the
  // colours within `radius`: a smooth low-pass, found through a grid of cells.
  std::unordered_map<uint64_t, std::vector<size_t>> cells;
  const auto cell_of = [radius](float x) { return static_cast<long long>(std::floor(x / radius)); };
  const auto key = [](long long x, long long y, long long z) {
    const auto q = [](long long v) { return static_cast<uint64_t>(v + (1 << 20)) & 0x1fffff; };
    return (q(x) << 42) | (q(y) << 21) | q(z);
  };
  for (size_t i = 0; i < scene->size(); ++i) {
    const Eigen::Vector3f p = Position(i, *scene);
    if (where(p)) cells[key(cell_of(p.x()), cell_of(p.y()), cell_of(p.z()))].push_back(i);
  }
  std::vector<std::pair<size_t, Eigen::Vector3f>> blurred;
  const double inv_two_sigma2 = 1.0 / (2.0 * 0.25 * radius * radius);
  for (const auto& [cell, members] : cells) {
    for (size_t i : members) {
      const Eigen::Vector3f p = Position(i, *scene);
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      double total = 0.0;
      const long long cx = cell_of(p.x()), cy = cell_of(p.y()), cz = cell_of(p.z());
      for (long long dx = -1; dx <= 1; ++dx) {
        for (long long dy = -1; dy <= 1; ++dy) {
          for (long long dz = -1; dz <= 1; ++dz) {
            const auto found = cells.find(key(cx + dx, cy + dy, cz + dz));
            if (found == cells.end()) continue;
            for (size_t j : found->second) {
              const double d2 = (Position(j, *scene) - p).cast<double>().squaredNorm();
              if (d2 > radius * radius) continue;
              const double w = std::exp(-d2 * inv_two_sigma2);
              sum += w * GetColor(j, *scene).cast<double>();
              total += w;
            }
          }
        }
      }
      blurred.emplace_back(i, (sum / total).cast<float>());
    }
  }
  const float log_factor = static_cast<float>(std::log(factor));
  for (const auto& [i, color] : blurred) {
    SetColor(i, color, scene);
    for (int a = 0; a < 2; ++a) scene->log_scales[3 * i + a] += log_factor;
  }
}

void FadeOpacity(const Region& where, double factor, GaussianScene* scene) {
  for (size_t i = 0; i < scene->size(); ++i) {
    if (!where(Position(i, *scene))) continue;
    const double opacity = 1.0 / (1.0 + std::exp(-static_cast<double>(scene->opacity_logits[i])));
    scene->opacity_logits[i] = Logit(std::clamp(opacity * factor, 1e-6, 1.0 - 1e-6));
  }
}

void AddFloaters(const Eigen::Vector3d& box_min, const Eigen::Vector3d& box_max, int count,
                 double size, uint64_t seed, GaussianScene* scene) {
  size_t i = scene->size();
  scene->Resize(i + static_cast<size_t>(count));
  const size_t k = static_cast<size_t>(scene->sh_coefficients());
  for (int f = 0; f < count; ++f, ++i) {
    CounterRng rng(seed, 0x666c6f6174ULL, static_cast<uint64_t>(f));  // "float"
    for (int a = 0; a < 3; ++a) {
      scene->positions[3 * i + a] =
          static_cast<float>(box_min[a] + (box_max[a] - box_min[a]) * rng.NextUniform());
      scene->log_scales[3 * i + a] = static_cast<float>(std::log(size * (0.5 + rng.NextUniform())));
    }
    Eigen::Quaterniond q(rng.NextSymmetric(1), rng.NextSymmetric(1), rng.NextSymmetric(1),
                         rng.NextSymmetric(1));
    q.normalize();
    scene->rotations[4 * i] = static_cast<float>(q.w());
    scene->rotations[4 * i + 1] = static_cast<float>(q.x());
    scene->rotations[4 * i + 2] = static_cast<float>(q.y());
    scene->rotations[4 * i + 3] = static_cast<float>(q.z());
    scene->opacity_logits[i] = Logit(0.4 + 0.4 * rng.NextUniform());
    for (size_t c = 0; c < 3 * k; ++c) scene->sh[i * 3 * k + c] = 0.0f;
    SetColor(i, Eigen::Vector3f(static_cast<float>(rng.NextUniform()), static_cast<float>(rng.NextUniform()),
                                static_cast<float>(rng.NextUniform())),
             scene);
  }
}

}  // namespace posecompass
