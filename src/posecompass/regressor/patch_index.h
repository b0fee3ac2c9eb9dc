// The map-relative regressor's second coordinate source (DESIGN §7,
// `coordinates: patch-index`): a per-scene nearest-neighbour index of image
// patches instead of a trained network. Each valid cell of every training
// frame contributes one entry: the 32x32-pixel patch centred on the cell (the
// image standardised per image and channel, then halved by 2x2 averaging, so
// 16x16x3 = 768 numbers, zero beyond the border), projected on the 64
// principal directions of all training patches and scaled to unit length,
// with the cell's target point. A query cell gets the point of the entry of
// largest cosine similarity; a query image byte-identical to a training frame
// never matches that frame's own cells (so the training frames' maps are
// those of their neighbours, as a held-out view would see them).
// Internal to the regressor module, like map_network.h.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "posecompass/regressor/image_cache.h"
#include "posecompass/synth/coordinate_maps.h"

namespace posecompass::internal {

class PatchIndex {
 public:
  static constexpr int kPatch = 32;       // pixels of the input image
  static constexpr int kPool = 2;         // 2x2 averaging before the patch is cut
  static constexpr int kDimensions = 64;  // principal directions kept

  PatchIndex() = default;
  // One entry per valid cell of targets[i] (a cell grid of images[i], cell 8).
  // Throws InputError when no cell is valid or sizes disagree.
  static PatchIndex Build(const ImageCache& images, const std::vector<CoordinateMap>& targets);

  bool empty() const { return points_.numel() == 0; }
  int64_t entries() const { return points_.size(0); }
  // The coordinate map of each image (its size must be the training frames').
  std::vector<CoordinateMap> Query(const ImageCache& images) const;

  void Save(torch::serialize::OutputArchive& archive) const;
  // Throws InputError (naming `where`) when the archive holds no valid index.
  static PatchIndex Load(torch::serialize::InputArchive& archive, const std::string& where);

 private:
  // [B, 768, rows, cols] patch vectors of images[begin, end).
  torch::Tensor Patches(const ImageCache& images, int64_t begin, int64_t end) const;

  int width_ = 0;  // image size of the training frames
  int height_ = 0;
  torch::Tensor mean_;         // [768]
  torch::Tensor basis_;        // [768, 64]
  torch::Tensor features_;     // [M, 64], unit rows
  torch::Tensor points_;       // [M, 3] world points, metres
  torch::Tensor frame_begin_;  // [N + 1] int64: entries of frame i are [begin[i], begin[i+1])
  std::vector<std::uint64_t> hashes_;  // per training frame, FNV-1a of its bytes
};

}  // namespace posecompass::internal
