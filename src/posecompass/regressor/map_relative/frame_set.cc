#include "posecompass/regressor/map_relative/frame_set.h"

#include <algorithm>
#include <utility>

#include "posecompass/util/error.h"

namespace posecompass::internal {
namespace {

std::uint64_t HashBytes(const std::uint8_t* data, size_t size) {
  std::uint64_t hash = 14695981039346656037ull;  // FNV-1a, 64 bits
  for (size_t i = 0; i < size; ++i) {
    hash ^= data[i];
    hash *= 1099511628211ull;
  }
  return hash;
}

}  // namespace

FrameSet FrameSet::Of(const ImageCache& images) {
  return Of(images.pixels.data(), static_cast<int64_t>(images.size()), images.width, images.height);
}

FrameSet FrameSet::Of(const std::uint8_t* pixels, int64_t count, int width, int height) {
  FrameSet set;
  set.bytes_ = static_cast<size_t>(width) * static_cast<size_t>(height) * 3;
  for (int64_t i = 0; i < count; ++i) {
    set.keys_.push_back(HashBytes(pixels + static_cast<size_t>(i) * set.bytes_, set.bytes_));
  }
  return set;
}

FrameSet FrameSet::FromKeys(std::vector<std::uint64_t> keys, int width, int height) {
  FrameSet set;
  set.bytes_ = static_cast<size_t>(width) * static_cast<size_t>(height) * 3;
  set.keys_ = std::move(keys);
  return set;
}

int64_t FrameSet::Find(const std::uint8_t* image) const {
  const std::uint64_t key = HashBytes(image, bytes_);
  const auto found = std::find(keys_.begin(), keys_.end(), key);
  return found == keys_.end() ? -1 : found - keys_.begin();
}

std::vector<int64_t> FrameSet::FindAll(const std::uint8_t* image) const {
  const std::uint64_t key = HashBytes(image, bytes_);
  std::vector<int64_t> frames;
  for (size_t f = 0; f < keys_.size(); ++f) {
    if (keys_[f] == key) frames.push_back(static_cast<int64_t>(f));
  }
  return frames;
}

void FrameSet::KeepMaps(const std::vector<CoordinateMap>& maps) {
  PC_ASSERT(static_cast<int64_t>(maps.size()) == size(),
            "{} maps for {} frames",
            maps.size(),
            keys_.size());
  const int64_t cells = maps.empty() ? 0 : static_cast<int64_t>(maps.front().size());
  maps_ = torch::empty({size(), cells, 3}, torch::kFloat32);
  float* kept = maps_.data_ptr<float>();
  for (int64_t i = 0; i < size(); ++i) {
    const CoordinateMap& map = maps[static_cast<size_t>(i)];
    PC_ASSERT(static_cast<int64_t>(map.size()) == cells, "map {} has another grid", i);
    std::copy_n(map.points.data()->data(), 3 * cells, kept + 3 * i * cells);
  }
}

void FrameSet::KeepMaps(const torch::Tensor& maps) {
  PC_ASSERT(maps.scalar_type() == torch::kFloat32 && maps.dim() == 3 && maps.size(0) == size() &&
                maps.size(2) == 3,
            "kept maps that do not fit {} frames",
            size());
  maps_ = maps.contiguous();
}

void FrameSet::CopyMap(int64_t frame, CoordinateMap* map) const {
  const int64_t cells = maps_.size(1);
  PC_ASSERT(frame >= 0 && frame < size() && static_cast<int64_t>(map->size()) == cells,
            "frame {} of {}, a map of {} cells for {}",
            frame,
            size(),
            map->size(),
            cells);
  std::copy_n(maps_.data_ptr<float>() + 3 * frame * cells, 3 * cells, map->points.data()->data());
}

}  // namespace posecompass::internal
