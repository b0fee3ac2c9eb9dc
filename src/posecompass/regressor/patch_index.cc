#include "posecompass/regressor/patch_index.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "posecompass/util/error.h"

namespace posecompass::internal {

namespace F = torch::nn::functional;

namespace {

constexpr int kCell = 8;
constexpr int64_t kBatch = 32;                                 // images per pass while building
constexpr int64_t kQueryImages = 4;                            // images per query block
constexpr int64_t kChunk = 4096;                               // index entries per similarity block
constexpr int kSide = PatchIndex::kPatch / PatchIndex::kPool;  // 16
constexpr int kStride = kCell / PatchIndex::kPool;             // 4
constexpr int kPadding = (PatchIndex::kPatch - kCell) / 2 / PatchIndex::kPool;  // 6: centred

std::uint64_t HashBytes(const std::uint8_t* data, size_t size) {
  std::uint64_t hash = 14695981039346656037ull;  // FNV-1a, 64 bits
  for (size_t i = 0; i < size; ++i) {
    hash ^= data[i];
    hash *= 1099511628211ull;
  }
  return hash;
}

// A map of cols x rows cells of kCell px, every cell valid, points zero.
CoordinateMap ValidGrid(int cols, int rows) {
  CoordinateMap map;
  map.cols = cols;
  map.rows = rows;
  map.cell = kCell;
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
                       pooled.size(2) * kPool / kCell,
                       pooled.size(3) * kPool / kCell});
}

PatchIndex PatchIndex::Build(const ImageCache& images,
                             const std::vector<CoordinateMap>& targets,
                             const std::vector<CoordinateMap>& fine_targets) {
  PC_CHECK_INPUT(images.size() == targets.size(),
                 "{} images but {} coordinate targets",
                 images.size(),
                 targets.size());
  PC_CHECK_INPUT(images.width % kCell == 0 && images.height % kCell == 0 && images.size() > 0,
                 "the patch index needs images whose sides are multiples of {} pixels",
                 kCell);
  PatchIndex index;
  index.width_ = images.width;
  index.height_ = images.height;
  const int cols = images.width / kCell;
  const int rows = images.height / kCell;
  const int64_t n = static_cast<int64_t>(images.size());
  // The valid cells of each frame, in frame order.
  std::vector<int64_t> begin(static_cast<size_t>(n) + 1, 0);
  std::vector<int64_t> cells;
  std::vector<float> points;
  for (int64_t i = 0; i < n; ++i) {
    const CoordinateMap& map = targets[static_cast<size_t>(i)];
    PC_CHECK_INPUT(map.cols == cols && map.rows == rows && map.cell == kCell,
                   "coordinate target {} is {}x{} cells of {} px, not {}x{} of {}",
                   i,
                   map.cols,
                   map.rows,
                   map.cell,
                   cols,
                   rows,
                   kCell);
    for (size_t c = 0; c < map.size(); ++c) {
      if (map.valid[c] == 0) continue;
      cells.push_back(i * cols * rows + static_cast<int64_t>(c));
      for (int k = 0; k < 3; ++k) points.push_back(map.points[c][k]);
    }
    begin[static_cast<size_t>(i) + 1] = static_cast<int64_t>(cells.size());
    index.hashes_.push_back(HashBytes(images.image(static_cast<size_t>(i)), images.ImageBytes()));
  }
  const int64_t m = static_cast<int64_t>(cells.size());
  PC_CHECK_INPUT(m > 0, "no valid cell in the coordinate targets (no depth?)");
  PC_CHECK_INPUT(fine_targets.empty() || fine_targets.size() == images.size(),
                 "{} images but {} fine coordinate targets",
                 images.size(),
                 fine_targets.size());
  const int fine_cols = images.width / kPool;
  const int fine_rows = images.height / kPool;
  for (size_t i = 0; i < fine_targets.size(); ++i) {
    const CoordinateMap& map = fine_targets[i];
    PC_CHECK_INPUT(map.cols == fine_cols && map.rows == fine_rows && map.cell == kPool,
                   "fine coordinate target {} is {}x{} cells of {} px, not {}x{} of {}",
                   i,
                   map.cols,
                   map.rows,
                   map.cell,
                   fine_cols,
                   fine_rows,
                   kPool);
  }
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
  for (int64_t b = 0; b < n; b += kBatch) {
    const torch::Tensor x = valid_patches(b, std::min(n, b + kBatch));
    sum += x.sum(0).to(torch::kFloat64);
    outer += x.t().matmul(x).to(torch::kFloat64);
  }
  const torch::Tensor mean = sum / static_cast<double>(m);
  const torch::Tensor covariance = outer / static_cast<double>(m) - torch::outer(mean, mean);
  const auto [values, vectors] = torch::linalg::eigh(covariance, "L");  // ascending
  index.mean_ = mean.to(torch::kFloat32);
  index.basis_ = vectors.slice(1, dims - kDimensions, dims).to(torch::kFloat32).contiguous();
  std::vector<torch::Tensor> features;
  for (int64_t b = 0; b < n; b += kBatch) {
    const torch::Tensor f =
        (valid_patches(b, std::min(n, b + kBatch)) - index.mean_).matmul(index.basis_);
    features.push_back(f / (f.norm(2, 1, true) + 1e-6));
  }
  index.features_ = torch::cat(features, 0).contiguous();
  index.points_ = torch::from_blob(points.data(), {m, 3}, torch::kFloat32).clone();
  index.frame_begin_ = torch::tensor(begin, torch::kInt64);
  if (!fine_targets.empty()) {
    index.entry_cells_ = all_cells.remainder(cols * rows);
    index.images_ = torch::from_blob(const_cast<std::uint8_t*>(images.pixels.data()),
                                     {n, images.height, images.width, 3},
                                     torch::kUInt8)
                        .clone();
    const int64_t fine_cells = static_cast<int64_t>(fine_cols) * fine_rows;
    index.fine_points_ = torch::empty({n, fine_rows, fine_cols, 3}, torch::kFloat32);
    index.fine_valid_ = torch::empty({n, fine_rows, fine_cols}, torch::kUInt8);
    float* fine_point = index.fine_points_.data_ptr<float>();
    std::uint8_t* fine_valid = index.fine_valid_.data_ptr<std::uint8_t>();
    for (int64_t i = 0; i < n; ++i) {
      const CoordinateMap& map = fine_targets[static_cast<size_t>(i)];
      std::copy_n(map.points.data()->data(), 3 * fine_cells, fine_point + 3 * i * fine_cells);
      std::copy_n(map.valid.data(), fine_cells, fine_valid + i * fine_cells);
    }
  }
  // The training frames' own maps (from their neighbours), computed once:
  // the head's fine-tunes and the zero-shot difficulty ask for them again.
  const std::vector<CoordinateMap> own = index.Compute(images);
  index.training_maps_ = torch::empty({n, cols * rows, 3}, torch::kFloat32);
  float* kept = index.training_maps_.data_ptr<float>();
  for (int64_t i = 0; i < n; ++i) {
    std::copy_n(own[static_cast<size_t>(i)].points.data()->data(),
                3 * cols * rows,
                kept + 3 * i * cols * rows);
  }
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
  if (!training_maps_.defined()) return Compute(images);
  // Training frames get their kept maps; the rest are computed.
  const int64_t cells = static_cast<int64_t>(width_ / kCell) * (height_ / kCell);
  const float* kept = training_maps_.data_ptr<float>();
  std::vector<CoordinateMap> maps(images.size());
  std::vector<int> missing;
  for (size_t k = 0; k < images.size(); ++k) {
    const std::uint64_t hash = HashBytes(images.image(k), images.ImageBytes());
    const auto frame = std::find(hashes_.begin(), hashes_.end(), hash);
    if (frame == hashes_.end()) {
      missing.push_back(static_cast<int>(k));
      continue;
    }
    const int64_t f = frame - hashes_.begin();
    maps[k] = ValidGrid(width_ / kCell, height_ / kCell);
    std::copy_n(kept + 3 * f * cells, 3 * cells, maps[k].points.data()->data());
  }
  if (missing.empty()) return maps;
  std::vector<CoordinateMap> computed =
      missing.size() == images.size() ? Compute(images) : Compute(images.Subset(missing));
  for (size_t i = 0; i < missing.size(); ++i) {
    maps[static_cast<size_t>(missing[i])] = std::move(computed[i]);
  }
  return maps;
}

std::vector<CoordinateMap> PatchIndex::Compute(const ImageCache& images) const {
  torch::NoGradGuard no_grad;
  const int cols = width_ / kCell;
  const int rows = height_ / kCell;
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
    // (query rows, index entries) that must not match: a query image equal
    // to a training frame against that frame's own cells.
    struct Exclusion {
      int64_t row_begin, row_end, entry_begin, entry_end;
    };
    std::vector<Exclusion> exclusions;
    for (int64_t k = first; k < last; ++k) {
      const std::uint64_t hash =
          HashBytes(images.image(static_cast<size_t>(k)), images.ImageBytes());
      for (size_t f = 0; f < hashes_.size(); ++f) {
        if (hashes_[f] != hash) continue;
        const int64_t row = (k - first) * cells;
        exclusions.push_back(
            {row, row + cells, begin[static_cast<int64_t>(f)], begin[static_cast<int64_t>(f) + 1]});
      }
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
  const int cols = width_ / kCell;
  const int rows = height_ / kCell;
  const int64_t cells = static_cast<int64_t>(cols) * rows;
  const int fine_cols = width_ / kPool;
  const int fine_rows = height_ / kPool;
  const int64_t fine_cells = static_cast<int64_t>(fine_cols) * fine_rows;
  constexpr int side = kRefineSide;
  constexpr int reach = kRefineReach;
  const int64_t dims = static_cast<int64_t>(side) * side * 3;
  const int span = 2 * reach + 1;
  const std::uint8_t* training = images_.data_ptr<std::uint8_t>();
  const float* fine_point = fine_points_.data_ptr<float>();
  const std::uint8_t* fine_valid = fine_valid_.data_ptr<std::uint8_t>();
  const int64_t* entry_cell = entry_cells_.data_ptr<int64_t>();
  const int64_t* begin = frame_begin_.data_ptr<int64_t>();
  const int64_t frames = frame_begin_.size(0) - 1;
  const int64_t rows_total = static_cast<int64_t>(best_entry.size());
  // The side x side x 3 patch of `image` centred on pixel corner (x, y),
  // edge pixels repeated outside, its channel means removed and scaled to unit
  // length (zero when flat).
  const auto cut = [&](const std::uint8_t* image, int x, int y, float* out) {
    float mean[3] = {0, 0, 0};
    int64_t d = 0;
    for (int py = y - side / 2; py < y + (side + 1) / 2; ++py) {
      const int cy = std::clamp(py, 0, height_ - 1);
      for (int px = x - side / 2; px < x + (side + 1) / 2; ++px) {
        const int cx = std::clamp(px, 0, width_ - 1);
        const std::uint8_t* pixel = image + (static_cast<int64_t>(cy) * width_ + cx) * 3;
        for (int ch = 0; ch < 3; ++ch, ++d) {
          out[d] = static_cast<float>(pixel[ch]);
          mean[ch] += out[d];
        }
      }
    }
    const float count = static_cast<float>(side * side);
    float norm = 0.0f;
    for (int64_t k = 0; k < dims; ++k) {
      out[k] -= mean[k % 3] / count;
      norm += out[k] * out[k];
    }
    const float scale = norm > 0 ? 1.0f / std::sqrt(norm) : 0.0f;
    for (int64_t k = 0; k < dims; ++k) out[k] *= scale;
  };
  // The candidates' region: the patches of every shift, edge pixels repeated.
  constexpr int region_side = side + 2 * reach;
  constexpr int row_values = side * 3;  // one patch row, interleaved channels
  at::parallel_for(0, rows_total, 8, [&](int64_t row_begin, int64_t row_end) {
    std::vector<float> query(static_cast<size_t>(dims));
    std::vector<float> region(static_cast<size_t>(region_side) * region_side * 3);
    std::vector<float> score(static_cast<size_t>(span * span));
    for (int64_t r = row_begin; r < row_end; ++r) {
      const int64_t c = r % cells;
      cut(images.image(static_cast<size_t>(first_image + r / cells)),
          static_cast<int>(c % cols) * kCell + kCell / 2,
          static_cast<int>(c / cols) * kCell + kCell / 2,
          query.data());
      const int64_t e = best_entry[static_cast<size_t>(r)];
      const int64_t frame = std::upper_bound(begin, begin + frames + 1, e) - begin - 1;
      const int64_t matched = entry_cell[e];
      const int centre_x = static_cast<int>(matched % cols) * kCell + kCell / 2;
      const int centre_y = static_cast<int>(matched / cols) * kCell + kCell / 2;
      const std::uint8_t* image = training + frame * static_cast<int64_t>(width_) * height_ * 3;
      const int left = centre_x - reach - side / 2;
      const int top = centre_y - reach - side / 2;
      for (int y = 0; y < region_side; ++y) {
        const int iy = std::clamp(top + y, 0, height_ - 1);
        for (int x = 0; x < region_side; ++x) {
          const int ix = std::clamp(left + x, 0, width_ - 1);
          const std::uint8_t* pixel = image + (static_cast<int64_t>(iy) * width_ + ix) * 3;
          float* out = region.data() + (static_cast<size_t>(y) * region_side + x) * 3;
          for (int ch = 0; ch < 3; ++ch) out[ch] = static_cast<float>(pixel[ch]);
        }
      }
      // The query has zero channel means, so its dot product with the raw
      // candidate equals that with the mean-removed one; the candidate's norm
      // comes from its channel sums and sum of squares.
      for (int i = 0; i < span * span; ++i) {
        const int sx = i % span;
        const int sy = i / span;
        float dot = 0.0f;
        float squares = 0.0f;
        float sums[3] = {0, 0, 0};
        for (int y = 0; y < side; ++y) {
          const float* window =
              region.data() + (static_cast<size_t>(sy + y) * region_side + sx) * 3;
          const float* q = query.data() + static_cast<size_t>(y) * row_values;
          for (int k = 0; k < row_values; ++k) {
            dot += window[k] * q[k];
            squares += window[k] * window[k];
          }
          for (int k = 0; k < row_values; k += 3) {
            sums[0] += window[k];
            sums[1] += window[k + 1];
            sums[2] += window[k + 2];
          }
        }
        const float n = static_cast<float>(side * side);
        const float norm =
            squares - (sums[0] * sums[0] + sums[1] * sums[1] + sums[2] * sums[2]) / n;
        score[static_cast<size_t>(i)] = norm > 1e-3f ? dot / std::sqrt(norm) : 0.0f;
      }
      int best = reach * span + reach;  // the centre wins ties
      for (int i = 0; i < span * span; ++i) {
        if (score[static_cast<size_t>(i)] > score[static_cast<size_t>(best)]) best = i;
      }
      const int bx = best % span;
      const int by = best / span;
      // A parabola through the best score and its two neighbours, per axis.
      const auto vertex = [&](int i, int step, int position) {
        if (position == 0 || position == span - 1) return 0.0;
        const double minus = score[static_cast<size_t>(i - step)];
        const double middle = score[static_cast<size_t>(i)];
        const double plus = score[static_cast<size_t>(i + step)];
        const double curvature = minus - 2 * middle + plus;
        return curvature < 0 ? std::clamp(0.5 * (minus - plus) / curvature, -0.5, 0.5) : 0.0;
      };
      const double x = centre_x + bx - reach + vertex(best, 1, bx);
      const double y = centre_y + by - reach + vertex(best, span, by);
      // Bilinear in the fine points (their centres at 2i + 1), over the valid ones.
      const double u = (x - 0.5 * kPool) / kPool;
      const double v = (y - 0.5 * kPool) / kPool;
      const int u0 = static_cast<int>(std::floor(u));
      const int v0 = static_cast<int>(std::floor(v));
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      double weight = 0.0;
      for (int dv = 0; dv <= 1; ++dv) {
        for (int du = 0; du <= 1; ++du) {
          const int fu = u0 + du;
          const int fv = v0 + dv;
          if (fu < 0 || fv < 0 || fu >= fine_cols || fv >= fine_rows) continue;
          const int64_t i = frame * fine_cells + static_cast<int64_t>(fv) * fine_cols + fu;
          if (fine_valid[i] == 0) continue;
          const double w = (du ? u - u0 : 1 - (u - u0)) * (dv ? v - v0 : 1 - (v - v0));
          sum +=
              w * Eigen::Vector3d(fine_point[3 * i], fine_point[3 * i + 1], fine_point[3 * i + 2]);
          weight += w;
        }
      }
      CoordinateMap& map = block[r / cells];
      if (!(weight > 1e-6)) continue;  // keep the coarse match's point
      map.points[static_cast<size_t>(c)] = (sum / weight).cast<float>();
    }
  });
}

void PatchIndex::Save(torch::serialize::OutputArchive& archive) const {
  std::vector<int64_t> hashes(hashes_.begin(), hashes_.end());
  archive.write("size",
                torch::tensor({static_cast<int64_t>(width_), static_cast<int64_t>(height_)}));
  archive.write("mean", mean_);
  archive.write("basis", basis_);
  archive.write("features", features_);
  archive.write("points", points_);
  archive.write("frame_begin", frame_begin_);
  archive.write("hashes", torch::tensor(hashes, torch::kInt64));
  if (training_maps_.defined()) archive.write("training_maps", training_maps_);
  if (refines()) {
    archive.write("entry_cells", entry_cells_);
    archive.write("images", images_);
    archive.write("fine_points", fine_points_);
    archive.write("fine_valid", fine_valid_);
  }
}

PatchIndex PatchIndex::Load(torch::serialize::InputArchive& archive, const std::string& where) {
  PatchIndex index;
  torch::Tensor size, hashes;
  try {
    archive.read("size", size);
    archive.read("mean", index.mean_);
    archive.read("basis", index.basis_);
    archive.read("features", index.features_);
    archive.read("points", index.points_);
    archive.read("frame_begin", index.frame_begin_);
    archive.read("hashes", hashes);
  } catch (const c10::Error& e) {
    ThrowInputError("{}: no readable patch index ({})", where, e.what_without_backtrace());
  }
  const int64_t dims = 3 * (kPatch / kPool) * (kPatch / kPool);
  const int64_t m = index.points_.dim() == 2 ? index.points_.size(0) : -1;
  const bool typed = index.mean_.scalar_type() == torch::kFloat32 &&
                     index.basis_.scalar_type() == torch::kFloat32 &&
                     index.features_.scalar_type() == torch::kFloat32 &&
                     index.points_.scalar_type() == torch::kFloat32 &&
                     index.frame_begin_.scalar_type() == torch::kInt64 &&
                     hashes.scalar_type() == torch::kInt64;
  const bool valid = typed && size.numel() == 2 && index.mean_.numel() == dims &&
                     index.basis_.dim() == 2 && index.basis_.size(0) == dims &&
                     index.basis_.size(1) == kDimensions && m > 0 && index.points_.size(1) == 3 &&
                     index.features_.dim() == 2 && index.features_.size(0) == m &&
                     index.features_.size(1) == kDimensions && index.frame_begin_.dim() == 1 &&
                     index.frame_begin_.size(0) == hashes.numel() + 1 &&
                     index.frame_begin_[-1].item<int64_t>() == m;
  PC_CHECK_INPUT(valid, "{}: the patch index's tensors do not fit together", where);
  index.width_ = static_cast<int>(size[0].item<int64_t>());
  index.height_ = static_cast<int>(size[1].item<int64_t>());
  PC_CHECK_INPUT(index.width_ > 0 && index.height_ > 0 && index.width_ % kCell == 0 &&
                     index.height_ % kCell == 0,
                 "{}: the patch index's frame size {}x{} is not a multiple of {} pixels",
                 where,
                 index.width_,
                 index.height_,
                 kCell);
  // The training frames' kept maps (absent in files of earlier versions:
  // then computed when asked for).
  try {
    archive.read("training_maps", index.training_maps_);
  } catch (const c10::Error&) {
    index.training_maps_ = torch::Tensor();
  }
  if (index.training_maps_.defined()) {
    const int64_t cells = static_cast<int64_t>(index.width_ / kCell) * (index.height_ / kCell);
    PC_CHECK_INPUT(
        index.training_maps_.scalar_type() == torch::kFloat32 &&
            index.training_maps_.sizes() == torch::IntArrayRef({hashes.numel(), cells, int64_t{3}}),
        "{}: the patch index's training maps do not fit its frames",
        where);
    index.training_maps_ = index.training_maps_.contiguous();
  }
  // The refinement's tensors: all four or none (an index built without fine targets).
  bool has_fine = true;
  try {
    archive.read("entry_cells", index.entry_cells_);
  } catch (const c10::Error&) {
    has_fine = false;
  }
  if (has_fine) {
    try {
      archive.read("images", index.images_);
      archive.read("fine_points", index.fine_points_);
      archive.read("fine_valid", index.fine_valid_);
    } catch (const c10::Error& e) {
      ThrowInputError(
          "{}: the patch index's refinement is incomplete ({})", where, e.what_without_backtrace());
    }
    const int64_t n = hashes.numel();
    const int64_t w = index.width_ / kPool;
    const int64_t h = index.height_ / kPool;
    const bool fits =
        index.entry_cells_.scalar_type() == torch::kInt64 && index.entry_cells_.dim() == 1 &&
        index.entry_cells_.size(0) == m && index.images_.scalar_type() == torch::kUInt8 &&
        index.images_.sizes() ==
            torch::IntArrayRef({n, int64_t{index.height_}, int64_t{index.width_}, 3}) &&
        index.fine_points_.scalar_type() == torch::kFloat32 &&
        index.fine_points_.sizes() == torch::IntArrayRef({n, h, w, 3}) &&
        index.fine_valid_.scalar_type() == torch::kUInt8 &&
        index.fine_valid_.sizes() == torch::IntArrayRef({n, h, w}) &&
        (m == 0 || (index.entry_cells_.min().item<int64_t>() >= 0 &&
                    index.entry_cells_.max().item<int64_t>() <
                        (index.width_ / kCell) * (index.height_ / kCell)));
    PC_CHECK_INPUT(fits, "{}: the patch index's refinement tensors do not fit together", where);
    index.entry_cells_ = index.entry_cells_.contiguous();
    index.images_ = index.images_.contiguous();
    index.fine_points_ = index.fine_points_.contiguous();
    index.fine_valid_ = index.fine_valid_.contiguous();
  }
  const torch::Tensor h = hashes.contiguous();
  for (int64_t i = 0; i < h.numel(); ++i) {
    index.hashes_.push_back(static_cast<std::uint64_t>(h[i].item<int64_t>()));
  }
  return index;
}

}  // namespace posecompass::internal
