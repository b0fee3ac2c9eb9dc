#include "posecompass/synth/degradations.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <utility>

#include "posecompass/synth/gaussian_access.h"
#include "posecompass/util/random.h"

namespace posecompass {

using synth_internal::GetColor;
using synth_internal::Logit;
using synth_internal::Position;
using synth_internal::SetColor;

namespace {

// Keeps the Gaussians for which keep(i) is true, in order.
template <typename Keep>
void Filter(const Keep& keep, GaussianScene* splat) {
  const size_t k = static_cast<size_t>(splat->sh_coefficients());
  size_t out = 0;
  for (size_t i = 0; i < splat->size(); ++i) {
    if (!keep(i)) continue;
    for (int a = 0; a < 3; ++a) {
      splat->positions[3 * out + a] = splat->positions[3 * i + a];
      splat->log_scales[3 * out + a] = splat->log_scales[3 * i + a];
    }
    for (int a = 0; a < 4; ++a) splat->rotations[4 * out + a] = splat->rotations[4 * i + a];
    splat->opacity_logits[out] = splat->opacity_logits[i];
    for (size_t c = 0; c < 3 * k; ++c) splat->sh[out * 3 * k + c] = splat->sh[i * 3 * k + c];
    ++out;
  }
  splat->Resize(out);
}

}  // namespace

void PunchHoles(
    const Region& where, double fraction, double hole_radius, uint64_t seed, GaussianScene* splat) {
  const double cell = 2.0 * hole_radius;
  Filter(
      [&](size_t i) {
        const Eigen::Vector3f p = Position(i, *splat);
        if (!where(p)) return true;
        for (int dx = -1; dx <= 1; ++dx) {
          for (int dy = -1; dy <= 1; ++dy) {
            for (int dz = -1; dz <= 1; ++dz) {
              const long long cx = static_cast<long long>(std::floor(p.x() / cell)) + dx;
              const long long cy = static_cast<long long>(std::floor(p.y() / cell)) + dy;
              const long long cz = static_cast<long long>(std::floor(p.z() / cell)) + dz;
              CounterRng rng(seed,
                             static_cast<uint64_t>(cx) * 1000003ULL + static_cast<uint64_t>(cy),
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
      splat);
}

void BlurGaussians(const Region& where, double factor, double radius, GaussianScene* splat) {
  // Neighbours are found through a grid of cells of size `radius`.
  std::unordered_map<uint64_t, std::vector<size_t>> cells;
  const auto cell_of = [radius](float x) { return static_cast<long long>(std::floor(x / radius)); };
  const auto key = [](long long x, long long y, long long z) {
    const auto q = [](long long v) { return static_cast<uint64_t>(v + (1 << 20)) & 0x1fffff; };
    return (q(x) << 42) | (q(y) << 21) | q(z);
  };
  for (size_t i = 0; i < splat->size(); ++i) {
    const Eigen::Vector3f p = Position(i, *splat);
    if (where(p)) cells[key(cell_of(p.x()), cell_of(p.y()), cell_of(p.z()))].push_back(i);
  }
  std::vector<std::pair<size_t, Eigen::Vector3f>> blurred;
  const double inv_two_sigma2 = 1.0 / (2.0 * 0.25 * radius * radius);
  for (const auto& [cell, members] : cells) {
    for (size_t i : members) {
      const Eigen::Vector3f p = Position(i, *splat);
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      double total = 0.0;
      const long long cx = cell_of(p.x()), cy = cell_of(p.y()), cz = cell_of(p.z());
      for (long long dx = -1; dx <= 1; ++dx) {
        for (long long dy = -1; dy <= 1; ++dy) {
          for (long long dz = -1; dz <= 1; ++dz) {
            const auto found = cells.find(key(cx + dx, cy + dy, cz + dz));
            if (found == cells.end()) continue;
            for (size_t j : found->second) {
              const double d2 = (Position(j, *splat) - p).cast<double>().squaredNorm();
              if (d2 > radius * radius) continue;
              const double w = std::exp(-d2 * inv_two_sigma2);
              sum += w * GetColor(j, *splat).cast<double>();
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
    SetColor(i, color, splat);
    for (int a = 0; a < 2; ++a) splat->log_scales[3 * i + a] += log_factor;
  }
}

void FadeOpacity(const Region& where, double factor, GaussianScene* splat) {
  for (size_t i = 0; i < splat->size(); ++i) {
    if (!where(Position(i, *splat))) continue;
    const double opacity = 1.0 / (1.0 + std::exp(-static_cast<double>(splat->opacity_logits[i])));
    splat->opacity_logits[i] = Logit(std::clamp(opacity * factor, 1e-6, 1.0 - 1e-6));
  }
}

void AddFloaters(const Box3d& box, int count, double size, uint64_t seed, GaussianScene* splat) {
  size_t i = splat->size();
  splat->Resize(i + static_cast<size_t>(count));
  const size_t k = static_cast<size_t>(splat->sh_coefficients());
  for (int f = 0; f < count; ++f, ++i) {
    CounterRng rng(seed, 0x666c6f6174ULL, static_cast<uint64_t>(f));  // "float"
    for (int a = 0; a < 3; ++a) {
      splat->positions[3 * i + a] =
          static_cast<float>(box.min[a] + (box.max[a] - box.min[a]) * rng.NextUniform());
      splat->log_scales[3 * i + a] = static_cast<float>(std::log(size * (0.5 + rng.NextUniform())));
    }
    Eigen::Quaterniond q(
        rng.NextSymmetric(1), rng.NextSymmetric(1), rng.NextSymmetric(1), rng.NextSymmetric(1));
    q.normalize();
    splat->rotations[4 * i] = static_cast<float>(q.w());
    splat->rotations[4 * i + 1] = static_cast<float>(q.x());
    splat->rotations[4 * i + 2] = static_cast<float>(q.y());
    splat->rotations[4 * i + 3] = static_cast<float>(q.z());
    splat->opacity_logits[i] = Logit(0.4 + 0.4 * rng.NextUniform());
    for (size_t c = 0; c < 3 * k; ++c) splat->sh[i * 3 * k + c] = 0.0f;
    SetColor(i,
             Eigen::Vector3f(static_cast<float>(rng.NextUniform()),
                             static_cast<float>(rng.NextUniform()),
                             static_cast<float>(rng.NextUniform())),
             splat);
  }
}

ViewCoverage::ViewCoverage(const std::vector<Pose>& world_from_cams, const Intrinsics& camera)
    : camera_(camera) {
  const size_t stride = std::max<size_t>(1, world_from_cams.size() / 120);
  for (size_t i = 0; i < world_from_cams.size(); i += stride) {
    cam_from_world_.push_back(world_from_cams[i].Inverse());
  }
}

double ViewCoverage::operator()(const Eigen::Vector3f& p_in_world) const {
  size_t seen = 0;
  for (const Pose& cam_from_world : cam_from_world_) {
    const Eigen::Vector3d p = cam_from_world * p_in_world.cast<double>();
    if (p.z() <= 0.2) continue;
    const double u = camera_.fx * p.x() / p.z() + camera_.cx;
    const double v = camera_.fy * p.y() / p.z() + camera_.cy;
    seen += u >= 0 && v >= 0 && u < camera_.width && v < camera_.height ? 1 : 0;
  }
  return static_cast<double>(seen) /
         static_cast<double>(std::max<size_t>(1, cam_from_world_.size()));
}

}  // namespace posecompass
