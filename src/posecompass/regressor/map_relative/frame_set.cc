#include "posecompass/regressor/map_relative/frame_set.h"

#include <algorithm>
#include <utility>

#include "posecompass/util/error.h"

namespace posecompass::internal {
namespace {

// The pixel key of files of before the names.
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
  std::vector<std::string> names;
  for (size_t i = 0; i < images.size(); ++i) names.push_back(images.name(i));
  return Named(std::move(names));
}

FrameSet FrameSet::Named(std::vector<std::string> names) {
  FrameSet set;
  set.names_ = std::move(names);
  for (size_t f = 0; f < set.names_.size(); ++f) {
    // An unnamed frame is never found; a repeated name finds its first frame.
    if (!set.names_[f].empty()) set.index_.emplace(set.names_[f], static_cast<int64_t>(f));
  }
  return set;
}

FrameSet FrameSet::OfPixels(const std::uint8_t* pixels, int64_t count, int width, int height) {
  std::vector<std::uint64_t> keys;
  const size_t bytes = static_cast<size_t>(width) * static_cast<size_t>(height) * 3;
  for (int64_t i = 0; i < count; ++i) {
    keys.push_back(HashBytes(pixels + static_cast<size_t>(i) * bytes, bytes));
  }
  return FromPixelKeys(std::move(keys), width, height);
}

FrameSet FrameSet::FromPixelKeys(std::vector<std::uint64_t> keys, int width, int height) {
  FrameSet set;
  set.by_pixels_ = true;
  set.bytes_ = static_cast<size_t>(width) * static_cast<size_t>(height) * 3;
  set.keys_ = std::move(keys);
  return set;
}

int64_t FrameSet::Find(const ImageCache& images, size_t k) const {
  if (by_pixels_) {
    PC_ASSERT(images.ImageBytes() == bytes_, "a query of another size than the frames");
    const std::uint64_t key = HashBytes(images.image(k), bytes_);
    const auto found = std::find(keys_.begin(), keys_.end(), key);
    return found == keys_.end() ? -1 : found - keys_.begin();
  }
  const std::string& name = images.name(k);
  if (name.empty()) return -1;
  const auto found = index_.find(name);
  return found == index_.end() ? -1 : found->second;
}

void FrameSet::KeepMaps(const std::vector<CoordinateMap>& maps) {
  PC_ASSERT(
      static_cast<int64_t>(maps.size()) == size(), "{} maps for {} frames", maps.size(), size());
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

void FrameSet::WriteNames(torch::serialize::OutputArchive& archive) const {
  c10::List<std::string> list;
  for (const std::string& name : names_) list.push_back(name);
  archive.write("frame_names", c10::IValue(list));
}

bool FrameSet::ReadNames(torch::serialize::InputArchive& archive,
                         const std::string& where,
                         int64_t count,
                         std::vector<std::string>* names) {
  c10::IValue value;
  if (!archive.try_read("frame_names", value)) return false;
  PC_CHECK_INPUT(value.isList(), "{}: the training frames' names are not a list", where);
  names->clear();
  for (const c10::IValue& name : value.toListRef()) {
    PC_CHECK_INPUT(name.isString(), "{}: a training frame's name is not a string", where);
    names->push_back(name.toStringRef());
  }
  PC_CHECK_INPUT(static_cast<int64_t>(names->size()) == count,
                 "{}: {} training frame names for {} frames",
                 where,
                 names->size(),
                 count);
  return true;
}

}  // namespace posecompass::internal
