#include "posecompass/regressor/map_relative/patch_index.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "posecompass/util/error.h"

namespace posecompass::internal {

namespace F = torch::nn::functional;

namespace {

constexpr int64_t kIndexBatch = 32;                            // images per pass while building
constexpr int64_t kQueryImages = 4;                            // images per query block
constexpr int64_t kChunk = 4096;                               // index entries per similarity block
constexpr int kSide = PatchIndex::kPatch / PatchIndex::kPool;  // 16
constexpr int kStride = kMapCell / PatchIndex::kPool;          // 4
constexpr int kPadding = (PatchIndex::kPatch - kMapCell) / 2 / PatchIndex::kPool;  // 6: centred

// A map of cols x rows cells of kMapCell px, every cell valid, points zero.
CoordinateMap ValidGrid(int cols, int rows) {
  CoordinateMap map;
  map.cols = cols;
  map.rows = rows;
  map.cell = kMapCell;
  map.points.assign(static_cast<size_t>(cols) * rows, Eigen::Vector3f::Zero());
  map.valid.assign(map.points.size(), 1);
  return map;
}

}  // namespace

torch::Tensor PatchIndex::Pooled(const ImageCache& images, int64_t begin, int64_t end) {
  const int64_t batch = end - begin;
  const torch::Tensor bytes =
      torch::from_blob(const_cast<std::uint8_t*>(images.image(static_cast<size_t>(begin))),
                       {batch, images.height, images.width, 3},
                       torch::kUInt8);
  const torch::Tensor x = bytes.permute({0, 3, 1, 2}).to(torch::kFloat32);  // [B, 3, H, W]
  const torch::Tensor standard =
      (x - x.mean({2, 3}, true)) / (x.std({2, 3}, /*unbiased=*/true, /*keepdim=*/true) + 1e-3);
  return F::avg_pool2d(standard, F::AvgPool2dFuncOptions(kPool));
}

torch::Tensor PatchIndex::Patches(const torch::Tensor& pooled) {
  const torch::Tensor columns =
      F::unfold(pooled, F::UnfoldFuncOptions({kSide, kSide}).stride(kStride).padding(kPadding));
  return columns.view({pooled.size(0),
                       columns.size(1),
                       pooled.size(2) * kPool / kMapCell,
                       pooled.size(3) * kPool / kMapCell});
}

PatchIndex PatchIndex::Build(const ImageCache& images,
                             const std::vector<CoordinateMap>& targets,
                             const std::vector<CoordinateMap>& fine_targets) {
  PC_CHECK_INPUT(images.size() == targets.size(),
                 "{} images but {} coordinate targets",
                 images.size(),
                 targets.size());
  PC_CHECK_INPUT(images.width % kMapCell == 0 && images.height % kMapCell == 0 && images.size() > 0,
                 "the patch index needs images whose sides are multiples of {} pixels",
                 kMapCell);
  PatchIndex index;
  index.width_ = images.width;
  index.height_ = images.height;
  const int cols = images.width / kMapCell;
  const int rows = images.height / kMapCell;
  const int64_t n = static_cast<int64_t>(images.size());
  // The valid cells of each frame, in frame order.
  std::vector<int64_t> begin(static_cast<size_t>(n) + 1, 0);
  std::vector<int64_t> cells;
  std::vector<float> points;
  for (int64_t i = 0; i < n; ++i) {
    const CoordinateMap& map = targets[static_cast<size_t>(i)];
    PC_CHECK_INPUT(map.cols == cols && map.rows == rows && map.cell == kMapCell,
                   "coordinate target {} is {}x{} cells of {} px, not {}x{} of {}",
                   i,
                   map.cols,
                   map.rows,
                   map.cell,
                   cols,
                   rows,
                   kMapCell);
    for (size_t c = 0; c < map.size(); ++c) {
      if (map.valid[c] == 0) continue;
      cells.push_back(i * cols * rows + static_cast<int64_t>(c));
      for (int k = 0; k < 3; ++k) points.push_back(map.points[c][k]);
    }
    begin[static_cast<size_t>(i) + 1] = static_cast<int64_t>(cells.size());
  }
  index.frames_ = FrameSet::Of(images);
  const int64_t m = static_cast<int64_t>(cells.size());
  PC_CHECK_INPUT(m > 0, "no valid cell in the coordinate targets (no depth?)");
  const torch::Tensor all_cells = torch::tensor(cells, torch::kInt64);
  torch::NoGradGuard no_grad;
  // The valid cells' patch vectors of images[b, e): [cells, 768].
  const auto valid_patches = [&](int64_t b, int64_t e) {
    const torch::Tensor p = Patches(Pooled(images, b, e));
    const torch::Tensor flat = p.permute({0, 2, 3, 1}).reshape({-1, p.size(1)});
    const torch::Tensor chosen =
        all_cells.slice(0, begin[static_cast<size_t>(b)], begin[static_cast<size_t>(e)]) -
        b * cols * rows;
    return flat.index_select(0, chosen);
  };
  // Pass 1: mean and covariance (accumulated in double); pass 2: projection.
  const int64_t dims = 3 * (kPatch / kPool) * (kPatch / kPool);
  torch::Tensor sum = torch::zeros({dims}, torch::kFloat64);
  torch::Tensor outer = torch::zeros({dims, dims}, torch::kFloat64);
  for (int64_t b = 0; b < n; b += kIndexBatch) {
    const torch::Tensor x = valid_patches(b, std::min(n, b + kIndexBatch));
    sum += x.sum(0).to(torch::kFloat64);
    outer += x.t().matmul(x).to(torch::kFloat64);
  }
  const torch::Tensor mean = sum / static_cast<double>(m);
  const torch::Tensor covariance = outer / static_cast<double>(m) - torch::outer(mean, mean);
  const auto [values, vectors] = torch::linalg::eigh(covariance, "L");  // ascending
  index.mean_ = mean.to(torch::kFloat32);
  index.basis_ = vectors.slice(1, dims - kDimensions, dims).to(torch::kFloat32).contiguous();
  std::vector<torch::Tensor> features;
  for (int64_t b = 0; b < n; b += kIndexBatch) {
    const torch::Tensor f =
        (valid_patches(b, std::min(n, b + kIndexBatch)) - index.mean_).matmul(index.basis_);
    features.push_back(f / (f.norm(2, 1, true) + 1e-6));
  }
  index.features_ = torch::cat(features, 0).contiguous();
  index.points_ = torch::from_blob(points.data(), {m, 3}, torch::kFloat32).clone();
  index.frame_begin_ = torch::tensor(begin, torch::kInt64);
  if (!fine_targets.empty()) {
    // Build() checks the fine targets' count and grid.
    index.matcher_ = FrameMatcher::Build(images, fine_targets);
    index.entry_cells_ = all_cells.remainder(cols * rows);
  }
  // The training frames' own maps (from their neighbours), computed once:
  // the head's fine-tunes and the zero-shot difficulty ask for them again.
  std::vector<int64_t> itself(images.size());
  std::iota(itself.begin(), itself.end(), 0);
  index.frames_.KeepMaps(index.Compute(images, itself));
  return index;
}

std::vector<CoordinateMap> PatchIndex::Query(const ImageCache& images) const {
  PC_CHECK_INPUT(!empty(), "the patch index is empty");
  PC_CHECK_INPUT(images.width == width_ && images.height == height_,
                 "images are {}x{} but the patch index was built from {}x{} frames",
                 images.width,
                 images.height,
                 width_,
                 height_);
  if (!frames_.has_maps()) {
    // A file of before the kept maps: each training frame searched again,
    // never matching its own cells.
    std::vector<int64_t> itself;
    for (size_t k = 0; k < images.size(); ++k) itself.push_back(frames_.Find(images, k));
    return Compute(images, itself);
  }
  // Training frames get their kept maps; the rest are computed.
  std::vector<CoordinateMap> maps(images.size());
  std::vector<int> missing;
  for (size_t k = 0; k < images.size(); ++k) {
    const int64_t frame = frames_.Find(images, k);
    if (frame < 0) {
      missing.push_back(static_cast<int>(k));
      continue;
    }
    maps[k] = ValidGrid(width_ / kMapCell, height_ / kMapCell);
    frames_.CopyMap(frame, &maps[k]);
  }
  if (missing.empty()) return maps;
  std::vector<CoordinateMap> computed =
      missing.size() == images.size() ? Compute(images, {}) : Compute(images.Subset(missing), {});
  for (size_t i = 0; i < missing.size(); ++i) {
    maps[static_cast<size_t>(missing[i])] = std::move(computed[i]);
  }
  return maps;
}

std::vector<CoordinateMap> PatchIndex::Compute(const ImageCache& images,
                                               const std::vector<int64_t>& itself) const {
  torch::NoGradGuard no_grad;
  const int cols = width_ / kMapCell;
  const int rows = height_ / kMapCell;
  const int64_t cells = static_cast<int64_t>(cols) * rows;
  const int64_t m = entries();
  const auto begin = frame_begin_.accessor<int64_t, 1>();
  const auto point = points_.accessor<float, 2>();
  const torch::Tensor entries_t = features_.t();  // [64, M] view
  std::vector<CoordinateMap> maps;
  maps.reserve(images.size());
  const int64_t n = static_cast<int64_t>(images.size());
  for (int64_t first = 0; first < n; first += kQueryImages) {
    const int64_t last = std::min(n, first + kQueryImages);
    const torch::Tensor p = Patches(Pooled(images, first, last));
    torch::Tensor q = (p.permute({0, 2, 3, 1}).reshape({-1, p.size(1)}) - mean_).matmul(basis_);
    q = (q / (q.norm(2, 1, true) + 1e-6)).contiguous();  // [B * cells, 64]
    // (query rows, index entries) that must not match: a query image that
    // is a training frame against that frame's own cells.
    struct Exclusion {
      int64_t row_begin, row_end, entry_begin, entry_end;
    };
    std::vector<Exclusion> exclusions;
    for (int64_t k = first; k < last && !itself.empty(); ++k) {
      const int64_t f = itself[static_cast<size_t>(k)];
      if (f < 0) continue;
      const int64_t row = (k - first) * cells;
      exclusions.push_back({row, row + cells, begin[f], begin[f + 1]});
    }
    // The best entry over chunks of the index (the earliest of equal ones).
    std::vector<float> best_value(static_cast<size_t>(q.size(0)),
                                  -std::numeric_limits<float>::infinity());
    std::vector<int64_t> best_entry(static_cast<size_t>(q.size(0)), 0);
    for (int64_t start = 0; start < m; start += kChunk) {
      const int64_t length = std::min(kChunk, m - start);
      torch::Tensor similarity = q.matmul(entries_t.narrow(1, start, length)).contiguous();
      for (const Exclusion& e : exclusions) {
        const int64_t lo = std::max(e.entry_begin, start);
        const int64_t hi = std::min(e.entry_end, start + length);
        if (lo >= hi) continue;
        similarity.narrow(0, e.row_begin, e.row_end - e.row_begin)
            .narrow(1, lo - start, hi - lo)
            .fill_(-std::numeric_limits<float>::infinity());
      }
      // The rows' maxima (vectorised), then, only in rows this chunk
      // improves, the first entry reaching it.
      const torch::Tensor maxima = similarity.amax(1).contiguous();
      const float* row_max = maxima.data_ptr<float>();
      const float* values = similarity.data_ptr<float>();
      at::parallel_for(0, similarity.size(0), 64, [&](int64_t row_begin, int64_t row_end) {
        for (int64_t r = row_begin; r < row_end; ++r) {
          if (!(row_max[r] > best_value[static_cast<size_t>(r)])) continue;
          const float* row = values + r * length;
          const int64_t j = std::find(row, row + length, row_max[r]) - row;
          best_value[static_cast<size_t>(r)] = row_max[r];
          best_entry[static_cast<size_t>(r)] = start + j;
        }
      });
    }
    const size_t block_begin = maps.size();
    for (int64_t k = first; k < last; ++k) {
      CoordinateMap map = ValidGrid(cols, rows);
      for (int64_t c = 0; c < cells; ++c) {
        const int64_t e = best_entry[static_cast<size_t>((k - first) * cells + c)];
        map.points[static_cast<size_t>(c)] = Eigen::Vector3f(point[e][0], point[e][1], point[e][2]);
      }
      maps.push_back(std::move(map));
    }
    if (refines()) Refine(images, first, best_entry, maps.data() + block_begin);
  }
  return maps;
}

void PatchIndex::Refine(const ImageCache& images,
                        int64_t first_image,
                        const std::vector<int64_t>& best_entry,
                        CoordinateMap* block) const {
  const int cols = width_ / kMapCell;
  const int64_t cells = static_cast<int64_t>(cols) * (height_ / kMapCell);
  const int64_t* entry_cell = entry_cells_.data_ptr<int64_t>();
  const int64_t* begin = frame_begin_.data_ptr<int64_t>();
  const int64_t frames = frame_begin_.size(0) - 1;
  at::parallel_for(0, static_cast<int64_t>(best_entry.size()), 8, [&](int64_t from, int64_t to) {
    FrameMatcher::Scratch scratch;
    std::vector<float> query(FrameMatcher::kPatchValues);
    for (int64_t r = from; r < to; ++r) {
      const int64_t c = r % cells;
      const int64_t e = best_entry[static_cast<size_t>(r)];
      const int64_t frame = std::upper_bound(begin, begin + frames + 1, e) - begin - 1;
      const int64_t matched = entry_cell[e];
      FrameMatcher::CutQuery(images.image(static_cast<size_t>(first_image + r / cells)),
                             width_,
                             height_,
                             static_cast<int>(c % cols) * kMapCell + kMapCell / 2,
                             static_cast<int>(c / cols) * kMapCell + kMapCell / 2,
                             query.data());
      const FrameMatcher::Match match =
          matcher_.Search(query.data(),
                          frame,
                          static_cast<int>(matched % cols) * kMapCell + kMapCell / 2,
                          static_cast<int>(matched / cols) * kMapCell + kMapCell / 2,
                          kRefineReach,
                          &scratch);
      // Without a valid fine point the coarse match's point stays.
      if (match.found) block[r / cells].points[static_cast<size_t>(c)] = match.point;
    }
  });
}

void PatchIndex::Save(torch::serialize::OutputArchive& archive) const {
  archive.write("size",
                torch::tensor({static_cast<int64_t>(width_), static_cast<int64_t>(height_)}));
  archive.write("mean", mean_);
  archive.write("basis", basis_);
  archive.write("features", features_);
  archive.write("points", points_);
  archive.write("frame_begin", frame_begin_);
  // A file of before the names, loaded, keeps its pixel keys (frame_set.h).
  if (frames_.by_pixels()) {
    std::vector<int64_t> hashes;
    for (const std::uint64_t key : frames_.pixel_keys())
      hashes.push_back(static_cast<int64_t>(key));
    archive.write("hashes", torch::tensor(hashes, torch::kInt64));
  } else {
    frames_.WriteNames(archive);
  }
  if (frames_.has_maps()) archive.write("training_maps", frames_.maps());
  if (refines()) {
    archive.write("entry_cells", entry_cells_);
    matcher_.Save(archive);
  }
}

PatchIndex PatchIndex::Load(torch::serialize::InputArchive& archive, const std::string& where) {
  PatchIndex index;
  torch::Tensor size;
  try {
    archive.read("size", size);
    archive.read("mean", index.mean_);
    archive.read("basis", index.basis_);
    archive.read("features", index.features_);
    archive.read("points", index.points_);
    archive.read("frame_begin", index.frame_begin_);
  } catch (const c10::Error& e) {
    ThrowInputError("{}: no readable patch index ({})", where, e.what_without_backtrace());
  }
  const int64_t dims = 3 * (kPatch / kPool) * (kPatch / kPool);
  const int64_t m = index.points_.dim() == 2 ? index.points_.size(0) : -1;
  const bool typed = index.mean_.scalar_type() == torch::kFloat32 &&
                     index.basis_.scalar_type() == torch::kFloat32 &&
                     index.features_.scalar_type() == torch::kFloat32 &&
                     index.points_.scalar_type() == torch::kFloat32 &&
                     index.frame_begin_.scalar_type() == torch::kInt64;
  const bool valid = typed && size.numel() == 2 && index.mean_.dim() == 1 &&
                     index.mean_.numel() == dims && index.basis_.dim() == 2 &&
                     index.basis_.size(0) == dims && index.basis_.size(1) == kDimensions && m > 0 &&
                     index.points_.size(1) == 3 && index.features_.dim() == 2 &&
                     index.features_.size(0) == m && index.features_.size(1) == kDimensions &&
                     index.frame_begin_.dim() == 1 && index.frame_begin_.size(0) >= 2 &&
                     index.frame_begin_[-1].item<int64_t>() == m;
  PC_CHECK_INPUT(valid, "{}: the patch index's tensors do not fit together", where);
  const int64_t frames = index.frame_begin_.size(0) - 1;
  // Each frame's entries are [begin[i], begin[i + 1]): from 0, never decreasing.
  index.frame_begin_ = index.frame_begin_.contiguous();
  const int64_t* begin = index.frame_begin_.data_ptr<int64_t>();
  PC_CHECK_INPUT(begin[0] == 0 && std::is_sorted(begin, begin + index.frame_begin_.size(0)),
                 "{}: the patch index's frame_begin does not start at 0 and never decrease",
                 where);
  const int64_t width = size[0].item<int64_t>();
  const int64_t height = size[1].item<int64_t>();
  constexpr int64_t kMaxSide = 4096;  // SceneCoordinateOptions' largest input
  PC_CHECK_INPUT(width > 0 && height > 0 && width <= kMaxSide && height <= kMaxSide &&
                     width % kMapCell == 0 && height % kMapCell == 0,
                 "{}: the patch index's frame size {}x{} is not a multiple of {} pixels in "
                 "[{}, {}]",
                 where,
                 width,
                 height,
                 kMapCell,
                 kMapCell,
                 kMaxSide);
  index.width_ = static_cast<int>(width);
  index.height_ = static_cast<int>(height);
  // The training frames' kept maps (absent in files of earlier versions:
  // then computed when asked for).
  torch::Tensor kept;
  try {
    archive.read("training_maps", kept);
  } catch (const c10::Error&) {
    kept = torch::Tensor();
  }
  if (kept.defined()) {
    const int64_t cells =
        static_cast<int64_t>(index.width_ / kMapCell) * (index.height_ / kMapCell);
    PC_CHECK_INPUT(kept.scalar_type() == torch::kFloat32 &&
                       kept.sizes() == torch::IntArrayRef({frames, cells, int64_t{3}}),
                   "{}: the patch index's training maps do not fit its frames",
                   where);
  }
  // The refinement's tensors: all four or none (an index built without fine targets).
  bool has_fine = true;
  try {
    archive.read("entry_cells", index.entry_cells_);
  } catch (const c10::Error&) {
    has_fine = false;
  }
  if (has_fine) {
    index.matcher_ = FrameMatcher::Load(archive, where, /*need_poses=*/false);
    const bool fits = index.matcher_.frames() == frames && index.matcher_.width() == index.width_ &&
                      index.matcher_.height() == index.height_ &&
                      index.entry_cells_.scalar_type() == torch::kInt64 &&
                      index.entry_cells_.dim() == 1 && index.entry_cells_.size(0) == m &&
                      (m == 0 || (index.entry_cells_.min().item<int64_t>() >= 0 &&
                                  index.entry_cells_.max().item<int64_t>() <
                                      (index.width_ / kMapCell) * (index.height_ / kMapCell)));
    PC_CHECK_INPUT(fits, "{}: the patch index's refinement tensors do not fit together", where);
    index.entry_cells_ = index.entry_cells_.contiguous();
  }
  // The frames' names; a file of before them has their pixel keys instead.
  std::vector<std::string> names;
  if (FrameSet::ReadNames(archive, where, frames, &names)) {
    index.frames_ = FrameSet::Named(std::move(names));
  } else {
    torch::Tensor hashes;
    try {
      archive.read("hashes", hashes);
    } catch (const c10::Error&) {
      ThrowInputError("{}: the patch index names none of its training frames", where);
    }
    PC_CHECK_INPUT(
        hashes.scalar_type() == torch::kInt64 && hashes.dim() == 1 && hashes.numel() == frames,
        "{}: the patch index's {} frame keys do not fit its {} frames",
        where,
        hashes.numel(),
        frames);
    const torch::Tensor h = hashes.contiguous();
    std::vector<std::uint64_t> keys;
    for (int64_t i = 0; i < h.numel(); ++i) {
      keys.push_back(static_cast<std::uint64_t>(h[i].item<int64_t>()));
    }
    index.frames_ = FrameSet::FromPixelKeys(std::move(keys), index.width_, index.height_);
  }
  if (kept.defined()) index.frames_.KeepMaps(kept);
  return index;
}

}  // namespace posecompass::internal
