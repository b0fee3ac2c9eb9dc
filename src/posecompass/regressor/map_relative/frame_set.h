// The training frames of a map-relative model as a set: which frame a query
// image is, and the coordinate map kept for each frame (the frame's own map,
// computed once from the other frames, so that a training frame asked for
// again gets it back unchanged).
//
// A query arrives as the pixels of an ImageCache, which carries no frame
// names, so a query is a training frame when its bytes are that frame's. The
// bytes are compared by their FNV-1a hash (64 bits); this class is the one
// place that decides it. Internal to the regressor module, like map_network.h.
#pragma once

#include <torch/types.h>  // the kept maps are a tensor: nothing else of libtorch

#include <cstdint>
#include <vector>

#include "posecompass/regressor/common/image_cache.h"
#include "posecompass/synth/coordinate_maps.h"

namespace posecompass::internal {

class FrameSet {
 public:
  FrameSet() = default;
  // The frames of `images`, no maps kept yet.
  static FrameSet Of(const ImageCache& images);
  // `count` frames of width x height x 3 bytes back to back at `pixels`.
  static FrameSet Of(const std::uint8_t* pixels, int64_t count, int width, int height);
  // Frames known by their keys (as keys() gave them: a model file's).
  static FrameSet FromKeys(std::vector<std::uint64_t> keys, int width, int height);

  int64_t size() const { return static_cast<int64_t>(keys_.size()); }
  bool empty() const { return keys_.empty(); }
  const std::vector<std::uint64_t>& keys() const { return keys_; }

  // The first frame that `image` (width x height x 3 bytes) is, or -1.
  int64_t Find(const std::uint8_t* image) const;
  // Every frame that `image` is, in order.
  std::vector<int64_t> FindAll(const std::uint8_t* image) const;

  // The kept maps: [size(), cells, 3] float32, one per frame, or undefined.
  bool has_maps() const { return maps_.defined(); }
  const torch::Tensor& maps() const { return maps_; }
  // Keeps maps[i] (each of `cells` cells) for frame i.
  void KeepMaps(const std::vector<CoordinateMap>& maps);
  // Keeps maps of [size(), cells, 3] float32 (a file's, checked by its reader).
  void KeepMaps(const torch::Tensor& maps);
  // The kept points of `frame` into map->points (of the kept maps' cells).
  void CopyMap(int64_t frame, CoordinateMap* map) const;

 private:
  size_t bytes_ = 0;  // of one frame
  std::vector<std::uint64_t> keys_;
  torch::Tensor maps_;
};

}  // namespace posecompass::internal
