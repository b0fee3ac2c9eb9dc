// The map-relative regressor's second coordinate source (DESIGN §7,
// `coordinates: patch-index`): a per-scene nearest-neighbour index of image
// patches instead of a trained network. Each valid cell of every training
// frame contributes one entry: the 32x32-pixel patch centred on the cell (the
// image standardised per image and channel, then halved by 2x2 averaging, so
// 16x16x3 = 768 numbers, zero beyond the border), projected on the 64
// principal directions of all training patches and scaled to unit length,
// with the cell's target point. A query cell gets the point of the entry of
// largest cosine similarity; a query image that is a training frame (by its
// name: FrameSet, frame_set.h) never matches that frame's own cells (so the
// training frames' maps are those of their neighbours, as a held-out view
// would see them).
//
// Given fine targets (one point per 2x2 pixels of every training frame), each
// match is then refined below a cell (FrameMatcher::Search of
// frame_matcher.h): the query cell's 16x16-pixel patch is searched in the
// matched frame up to half a cell (4 px) around the matched cell's centre,
// and the point is the frame's fine points at the best match. Without fine
// targets, or where no fine point is valid, the point is the matched cell's
// target.
// Internal to the regressor module, like map_network.h.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "posecompass/regressor/common/image_cache.h"
#include "posecompass/regressor/map_relative/frame_matcher.h"
#include "posecompass/regressor/map_relative/frame_set.h"
#include "posecompass/synth/coordinate_maps.h"

namespace posecompass::internal {

class PatchIndex {
 public:
  static constexpr int kPatch = 32;       // pixels of the input image
  static constexpr int kPool = 2;         // 2x2 averaging before the patch is cut
  static constexpr int kDimensions = 64;  // principal directions kept
  static constexpr int kRefineReach = 4;  // refinement: shifts each way, pixels

  PatchIndex() = default;
  // One entry per valid cell of targets[i] (a cell grid of images[i], cell 8);
  // fine_targets, empty or one map of cell 2 (kPool) per image, turn on the
  // sub-cell refinement. Throws InputError when no cell is valid or sizes
  // disagree.
  static PatchIndex Build(const ImageCache& images,
                          const std::vector<CoordinateMap>& targets,
                          const std::vector<CoordinateMap>& fine_targets = {});

  bool empty() const { return points_.numel() == 0; }
  bool refines() const { return !matcher_.empty(); }
  int64_t entries() const { return points_.size(0); }
  // The coordinate map of each image (its size must be the training frames').
  // A training frame's own map (from its neighbours) is computed once, when
  // the index is built, and kept with it.
  std::vector<CoordinateMap> Query(const ImageCache& images) const;

  void Save(torch::serialize::OutputArchive& archive) const;
  // Throws InputError (naming `where`) when the archive holds no valid index.
  static PatchIndex Load(torch::serialize::InputArchive& archive, const std::string& where);

 private:
  // [B, 3, H / 2, W / 2]: images[begin, end) standardised and averaged 2x2.
  static torch::Tensor Pooled(const ImageCache& images, int64_t begin, int64_t end);
  // [B, 768, rows, cols] patch vectors of pooled images.
  static torch::Tensor Patches(const torch::Tensor& pooled);
  // The maps of `images`, searched (Query without the kept maps), image k
  // never matching the cells of training frame itself[k] (-1: of none;
  // `itself` empty: none is a training frame).
  std::vector<CoordinateMap> Compute(const ImageCache& images,
                                     const std::vector<int64_t>& itself) const;
  // Moves each query cell's matched point below a cell (see the file
  // comment): images[first_image, ...) are the query images of `block`, and
  // best_entry[r] the match of cell r % cells of block[r / cells].
  void Refine(const ImageCache& images,
              int64_t first_image,
              const std::vector<int64_t>& best_entry,
              CoordinateMap* block) const;

  int width_ = 0;  // image size of the training frames
  int height_ = 0;
  torch::Tensor mean_;         // [768]
  torch::Tensor basis_;        // [768, 64]
  torch::Tensor features_;     // [M, 64], unit rows
  torch::Tensor points_;       // [M, 3] world points, metres
  torch::Tensor frame_begin_;  // [N + 1] int64: entries of frame i are [begin[i], begin[i+1])
  // The training frames, with each one's map as Compute gives it ([N, cells, 3]).
  FrameSet frames_;
  // The refinement's data (empty without fine targets).
  torch::Tensor entry_cells_;  // [M] int64: the cell of each entry in its frame
  FrameMatcher matcher_;       // the training frames and their fine points
};

}  // namespace posecompass::internal
