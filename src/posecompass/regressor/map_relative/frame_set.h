// The training frames of a map-relative model as a set: which frame a query
// image is, and the coordinate map kept for each frame (the frame's own map,
// computed once from the other frames, so that a training frame asked for
// again gets it back unchanged).
//
// A query is a training frame when its name (ImageCache::names) is that
// frame's name; this class is the one place that decides it. Two images
// with the same pixels but different names are different frames, and a query
// without a name is never a training frame (it is refined or searched as a
// new view): an image the caller did not name has no frame to be.
//
// Model files written before the frames had names kept a 64-bit FNV-1a hash
// of each frame's pixels instead (the patch index's "hashes"; the frame
// refinement's stored images). Such a file's frames are told as they were
// then: a query is a training frame when its pixels hash to that frame's
// key, whatever its name (FromPixelKeys, OfPixels).
// Internal to the regressor module, like map_network.h.
#pragma once

#include <torch/serialize/archive.h>  // the frames' names are read from and written to archives
#include <torch/types.h>              // the kept maps are a tensor

#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "posecompass/regressor/common/image_cache.h"
#include "posecompass/synth/coordinate_maps.h"

namespace posecompass::internal {

class FrameSet {
 public:
  FrameSet() = default;
  // The frames of `images`, known by their names, no maps kept yet.
  static FrameSet Of(const ImageCache& images);
  // Frames known by their names (a model file's).
  static FrameSet Named(std::vector<std::string> names);
  // A file of before the names: frames known by the pixel keys of `count`
  // frames of width x height x 3 bytes back to back at `pixels`, or by the
  // keys themselves (the patch index's "hashes").
  static FrameSet OfPixels(const std::uint8_t* pixels, int64_t count, int width, int height);
  static FrameSet FromPixelKeys(std::vector<std::uint64_t> keys, int width, int height);

  int64_t size() const { return by_pixels_ ? static_cast<int64_t>(keys_.size()) : names_size(); }
  bool empty() const { return size() == 0; }
  // The frames' names (empty for a file of before the names).
  const std::vector<std::string>& names() const { return names_; }
  bool by_pixels() const { return by_pixels_; }
  const std::vector<std::uint64_t>& pixel_keys() const { return keys_; }

  // The first frame that image k of `images` is, or -1.
  int64_t Find(const ImageCache& images, size_t k) const;

  // The kept maps: [size(), cells, 3] float32, one per frame, or undefined.
  bool has_maps() const { return maps_.defined(); }
  const torch::Tensor& maps() const { return maps_; }
  // Keeps maps[i] (each of `cells` cells) for frame i.
  void KeepMaps(const std::vector<CoordinateMap>& maps);
  // Keeps maps of [size(), cells, 3] float32 (a file's, checked by its reader).
  void KeepMaps(const torch::Tensor& maps);
  // The kept points of `frame` into map->points (of the kept maps' cells).
  void CopyMap(int64_t frame, CoordinateMap* map) const;

  // Writes names() as "frame_names" (a list of strings).
  void WriteNames(torch::serialize::OutputArchive& archive) const;
  // The "frame_names" of `archive` into *names, false when it has none (a
  // file of before the names); throws InputError naming `where` when they
  // are not `count` strings.
  static bool ReadNames(torch::serialize::InputArchive& archive,
                        const std::string& where,
                        int64_t count,
                        std::vector<std::string>* names);

 private:
  int64_t names_size() const { return static_cast<int64_t>(names_.size()); }

  std::vector<std::string> names_;
  std::unordered_map<std::string, int64_t> index_;  // name -> its first frame
  // Files of before the names only:
  bool by_pixels_ = false;
  size_t bytes_ = 0;  // of one frame
  std::vector<std::uint64_t> keys_;
  torch::Tensor maps_;
};

}  // namespace posecompass::internal
