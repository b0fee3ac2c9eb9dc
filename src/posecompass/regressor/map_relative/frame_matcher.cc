#include "posecompass/regressor/map_relative/frame_matcher.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "posecompass/pnp/pnp.h"
#include "posecompass/util/error.h"

namespace posecompass::internal {

ImageCache FrameMatcher::Images() const {
  ImageCache images;
  images.width = width_;
  images.height = height_;
  if (empty()) return images;
  const std::uint8_t* pixels = images_.data_ptr<std::uint8_t>();
  images.pixels.assign(pixels, pixels + images_.numel());
  return images;
}

std::vector<CoordinateMap> FrameMatcher::FineTargets() const {
  std::vector<CoordinateMap> maps;
  if (empty()) return maps;
  const int64_t fine_rows = fine_points_.size(1);
  const int64_t fine_cols = fine_points_.size(2);
  const int64_t fine_cells = fine_rows * fine_cols;
  const float* points = fine_points_.data_ptr<float>();
  const std::uint8_t* valid = fine_valid_.data_ptr<std::uint8_t>();
  for (int64_t i = 0; i < frames(); ++i) {
    CoordinateMap map;
    map.cell = kFine;
    map.cols = static_cast<int>(fine_cols);
    map.rows = static_cast<int>(fine_rows);
    map.points.resize(static_cast<size_t>(fine_cells));
    std::copy_n(points + 3 * i * fine_cells, 3 * fine_cells, map.points.data()->data());
    map.valid.assign(valid + i * fine_cells, valid + (i + 1) * fine_cells);
    maps.push_back(std::move(map));
  }
  return maps;
}

FrameMatcher FrameMatcher::Build(const ImageCache& images,
                                 const std::vector<CoordinateMap>& fine_targets,
                                 const std::vector<Pose>& poses) {
  PC_CHECK_INPUT(images.size() > 0 && fine_targets.size() == images.size(),
                 "{} images but {} fine coordinate targets",
                 images.size(),
                 fine_targets.size());
  PC_CHECK_INPUT(poses.empty() || poses.size() == images.size(),
                 "{} images but {} poses",
                 images.size(),
                 poses.size());
  const int fine_cols = images.width / kFine;
  const int fine_rows = images.height / kFine;
  for (size_t i = 0; i < fine_targets.size(); ++i) {
    const CoordinateMap& map = fine_targets[i];
    PC_CHECK_INPUT(map.cols == fine_cols && map.rows == fine_rows && map.cell == kFine,
                   "fine coordinate target {} is {}x{} cells of {} px, not {}x{} of {}",
                   i,
                   map.cols,
                   map.rows,
                   map.cell,
                   fine_cols,
                   fine_rows,
                   kFine);
  }
  FrameMatcher matcher;
  matcher.width_ = images.width;
  matcher.height_ = images.height;
  const int64_t n = static_cast<int64_t>(images.size());
  matcher.images_ = torch::from_blob(const_cast<std::uint8_t*>(images.pixels.data()),
                                     {n, images.height, images.width, 3},
                                     torch::kUInt8)
                        .clone();
  const int64_t fine_cells = static_cast<int64_t>(fine_cols) * fine_rows;
  matcher.fine_points_ = torch::empty({n, fine_rows, fine_cols, 3}, torch::kFloat32);
  matcher.fine_valid_ = torch::empty({n, fine_rows, fine_cols}, torch::kUInt8);
  float* fine_point = matcher.fine_points_.data_ptr<float>();
  std::uint8_t* fine_valid = matcher.fine_valid_.data_ptr<std::uint8_t>();
  for (int64_t i = 0; i < n; ++i) {
    const CoordinateMap& map = fine_targets[static_cast<size_t>(i)];
    std::copy_n(map.points.data()->data(), 3 * fine_cells, fine_point + 3 * i * fine_cells);
    std::copy_n(map.valid.data(), fine_cells, fine_valid + i * fine_cells);
  }
  matcher.poses_ = poses;
  return matcher;
}

void FrameMatcher::CutQuery(
    const std::uint8_t* image, int width, int height, int x, int y, float* out) {
  constexpr int side = kSide;
  float mean[3] = {0, 0, 0};
  int64_t d = 0;
  for (int py = y - side / 2; py < y + (side + 1) / 2; ++py) {
    const int cy = std::clamp(py, 0, height - 1);
    for (int px = x - side / 2; px < x + (side + 1) / 2; ++px) {
      const int cx = std::clamp(px, 0, width - 1);
      const std::uint8_t* pixel = image + (static_cast<int64_t>(cy) * width + cx) * 3;
      for (int ch = 0; ch < 3; ++ch, ++d) {
        out[d] = static_cast<float>(pixel[ch]);
        mean[ch] += out[d];
      }
    }
  }
  const float count = static_cast<float>(side * side);
  float norm = 0.0f;
  for (int64_t k = 0; k < kPatchValues; ++k) {
    out[k] -= mean[k % 3] / count;
    norm += out[k] * out[k];
  }
  const float scale = norm > 0 ? 1.0f / std::sqrt(norm) : 0.0f;
  for (int64_t k = 0; k < kPatchValues; ++k) out[k] *= scale;
}

FrameMatcher::Match FrameMatcher::Search(const float* query,
                                         int64_t frame,
                                         int centre_x,
                                         int centre_y,
                                         int reach,
                                         Scratch* scratch) const {
  constexpr int side = kSide;
  const int span = 2 * reach + 1;
  const int region_side = side + 2 * reach;
  constexpr int row_values = side * 3;  // one patch row, interleaved channels
  scratch->values.resize(static_cast<size_t>(region_side * region_side * 3 + span * span));
  float* region = scratch->values.data();
  float* score = region + region_side * region_side * 3;
  // The candidates' region in the training frame: the patches of every
  // shift, edge pixels repeated.
  const std::uint8_t* image =
      images_.data_ptr<std::uint8_t>() + frame * static_cast<int64_t>(width_) * height_ * 3;
  const int left = centre_x - reach - side / 2;
  const int top = centre_y - reach - side / 2;
  for (int y = 0; y < region_side; ++y) {
    const int iy = std::clamp(top + y, 0, height_ - 1);
    for (int x = 0; x < region_side; ++x) {
      const int ix = std::clamp(left + x, 0, width_ - 1);
      const std::uint8_t* pixel = image + (static_cast<int64_t>(iy) * width_ + ix) * 3;
      float* out = region + (static_cast<size_t>(y) * region_side + x) * 3;
      for (int ch = 0; ch < 3; ++ch) out[ch] = static_cast<float>(pixel[ch]);
    }
  }
  // The query has zero channel means, so its dot product with the raw
  // candidate equals that with the mean-removed one; the candidate's norm
  // comes from its channel sums and sum of squares, read from summed-area
  // tables of the region (doubles: the norm is a difference of large sums).
  const int table_side = region_side + 1;
  std::vector<double>& table = scratch->table;
  table.assign(static_cast<size_t>(table_side) * table_side * 4, 0.0);
  for (int y = 0; y < region_side; ++y) {
    double row[4] = {0, 0, 0, 0};
    for (int x = 0; x < region_side; ++x) {
      const float* pixel = region + (static_cast<size_t>(y) * region_side + x) * 3;
      for (int ch = 0; ch < 3; ++ch) {
        row[ch] += pixel[ch];
        row[3] += static_cast<double>(pixel[ch]) * pixel[ch];
      }
      double* out = table.data() + (static_cast<size_t>(y + 1) * table_side + x + 1) * 4;
      const double* above = out - static_cast<size_t>(table_side) * 4;
      for (int k = 0; k < 4; ++k) out[k] = above[k] + row[k];
    }
  }
  const auto box = [&](int x, int y, int k) {
    const auto at = [&](int tx, int ty) {
      return table[(static_cast<size_t>(ty) * table_side + tx) * 4 + static_cast<size_t>(k)];
    };
    return at(x + side, y + side) - at(x, y + side) - at(x + side, y) + at(x, y);
  };
  using Row = Eigen::Map<const Eigen::Matrix<float, row_values, 1>>;
  const double n = static_cast<double>(side) * side;
  for (int i = 0; i < span * span; ++i) {
    const int sx = i % span;
    const int sy = i / span;
    float dot = 0.0f;
    for (int y = 0; y < side; ++y) {
      dot += Row(region + (static_cast<size_t>(sy + y) * region_side + sx) * 3)
                 .dot(Row(query + static_cast<size_t>(y) * row_values));
    }
    const double sum_r = box(sx, sy, 0);
    const double sum_g = box(sx, sy, 1);
    const double sum_b = box(sx, sy, 2);
    const double norm = box(sx, sy, 3) - (sum_r * sum_r + sum_g * sum_g + sum_b * sum_b) / n;
    score[i] = norm > 1e-3 ? static_cast<float>(dot / std::sqrt(norm)) : 0.0f;
  }
  int best = reach * span + reach;  // the centre wins ties
  for (int i = 0; i < span * span; ++i) {
    if (score[i] > score[best]) best = i;
  }
  const int bx = best % span;
  const int by = best / span;
  // A parabola through the best score and its two neighbours, per axis.
  const auto vertex = [&](int i, int step, int position) {
    if (position == 0 || position == span - 1) return 0.0;
    const double minus = score[i - step];
    const double middle = score[i];
    const double plus = score[i + step];
    const double curvature = minus - 2 * middle + plus;
    return curvature < 0 ? std::clamp(0.5 * (minus - plus) / curvature, -0.5, 0.5) : 0.0;
  };
  const double x = centre_x + bx - reach + vertex(best, 1, bx);
  const double y = centre_y + by - reach + vertex(best, span, by);
  // Bilinear in the fine points (their centres at 2i + 1), over the valid ones.
  const int fine_cols = width_ / kFine;
  const int fine_rows = height_ / kFine;
  const int64_t fine_cells = static_cast<int64_t>(fine_cols) * fine_rows;
  const float* fine_point = fine_points_.data_ptr<float>();
  const std::uint8_t* fine_valid = fine_valid_.data_ptr<std::uint8_t>();
  const double u = (x - 0.5 * kFine) / kFine;
  const double v = (y - 0.5 * kFine) / kFine;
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
      sum += w * Eigen::Vector3d(fine_point[3 * i], fine_point[3 * i + 1], fine_point[3 * i + 2]);
      weight += w;
    }
  }
  Match match;
  match.score = score[best];
  match.found = weight > 1e-6;
  if (match.found) match.point = (sum / weight).cast<float>();
  return match;
}

void FrameMatcher::RefineMaps(const ImageCache& images,
                              const Intrinsics& camera,
                              const FrameRefineOptions& options,
                              const std::vector<int64_t>& itself,
                              std::vector<CoordinateMap>* maps) const {
  options.Check();
  PC_ASSERT(itself.empty() || itself.size() == maps->size(),
            "{} own frames for {} maps",
            itself.size(),
            maps->size());
  PC_CHECK_INPUT(has_poses(), "the frame refinement needs the training frames' poses");
  PC_CHECK_INPUT(
      images.width == width_ && images.height == height_ && maps->size() == images.size(),
      "{} maps of {}x{} images, but the training frames are {}x{}",
      maps->size(),
      images.width,
      images.height,
      width_,
      height_);
  const int cols = width_ / kMapCell;
  const int rows = height_ / kMapCell;
  const int64_t cells = static_cast<int64_t>(cols) * rows;
  for (const CoordinateMap& map : *maps) {
    PC_CHECK_INPUT(map.cols == cols && map.rows == rows && map.cell == kMapCell,
                   "a map of {}x{} cells of {} px, not {}x{} of {}",
                   map.cols,
                   map.rows,
                   map.cell,
                   cols,
                   rows,
                   kMapCell);
  }
  const std::vector<CoordinateMap> original = *maps;
  for (int round = 0; round < options.rounds; ++round) {
    // Each round starts from the original points, its pose from the last round's map.
    const std::vector<CoordinateMap> posed = *maps;
    *maps = original;
    at::parallel_for(0, static_cast<int64_t>(maps->size()), 1, [&](int64_t begin, int64_t end) {
      Scratch scratch;
      std::vector<float> queries(static_cast<size_t>(cells * kPatchValues));
      std::vector<std::pair<double, int64_t>> order;
      std::vector<float> best_score(static_cast<size_t>(cells));
      for (int64_t i = begin; i < end; ++i) {
        const CoordinateMap& from = posed[static_cast<size_t>(i)];
        const PnpResult pnp =
            SolvePnpFromCells(from.points, from.valid, from.cols, from.rows, camera, from.cell);
        if (!pnp.found) continue;
        const Pose& estimate = pnp.world_from_cam;
        const std::uint8_t* query = images.image(static_cast<size_t>(i));
        const int64_t own = itself.empty() ? -1 : itself[static_cast<size_t>(i)];
        order.clear();
        for (int64_t f = 0; f < frames(); ++f) {
          if (f == own) continue;
          const Pose& pose = poses_[static_cast<size_t>(f)];
          order.emplace_back(
              (pose.translation - estimate.translation).norm() +
                  options.metres_per_radian * pose.rotation.angularDistance(estimate.rotation),
              f);
        }
        const size_t nearest = std::min(order.size(), static_cast<size_t>(options.frames));
        std::partial_sort(
            order.begin(), order.begin() + static_cast<std::ptrdiff_t>(nearest), order.end());
        for (int64_t c = 0; c < cells; ++c) {
          CutQuery(query,
                   width_,
                   height_,
                   static_cast<int>(c % cols) * kMapCell + kMapCell / 2,
                   static_cast<int>(c / cols) * kMapCell + kMapCell / 2,
                   queries.data() + c * kPatchValues);
        }
        CoordinateMap& map = (*maps)[static_cast<size_t>(i)];
        const CoordinateMap& source = original[static_cast<size_t>(i)];
        std::fill(best_score.begin(), best_score.end(), -2.0f);  // below any correlation
        for (size_t j = 0; j < nearest; ++j) {
          const int64_t f = order[j].second;
          const Pose& pose = poses_[static_cast<size_t>(f)];
          const Eigen::Matrix3d cam_from_world = pose.RotationMatrix().transpose();
          for (int64_t c = 0; c < cells; ++c) {
            if (source.valid[static_cast<size_t>(c)] == 0) continue;
            const Eigen::Vector3d x =
                cam_from_world *
                (source.points[static_cast<size_t>(c)].cast<double>() - pose.translation);
            if (x.z() <= 1e-6) continue;
            const double u = camera.fx * x.x() / x.z() + camera.cx;
            const double v = camera.fy * x.y() / x.z() + camera.cy;
            if (!(u >= 0 && v >= 0 && u < width_ && v < height_)) continue;
            const Match match = Search(queries.data() + c * kPatchValues,
                                       f,
                                       static_cast<int>(u / kMapCell) * kMapCell + kMapCell / 2,
                                       static_cast<int>(v / kMapCell) * kMapCell + kMapCell / 2,
                                       options.reach,
                                       &scratch);
            if (match.found && match.score > best_score[static_cast<size_t>(c)]) {
              best_score[static_cast<size_t>(c)] = match.score;
              map.points[static_cast<size_t>(c)] = match.point;
            }
          }
        }
      }
    });
  }
}

void FrameMatcher::Save(torch::serialize::OutputArchive& archive) const {
  archive.write("images", images_);
  archive.write("fine_points", fine_points_);
  archive.write("fine_valid", fine_valid_);
  if (poses_.empty()) return;
  torch::Tensor poses = torch::empty({frames(), 7}, torch::kFloat64);
  auto p = poses.accessor<double, 2>();
  for (int64_t i = 0; i < frames(); ++i) {
    const Pose& pose = poses_[static_cast<size_t>(i)];
    const double values[7] = {pose.translation.x(),
                              pose.translation.y(),
                              pose.translation.z(),
                              pose.rotation.w(),
                              pose.rotation.x(),
                              pose.rotation.y(),
                              pose.rotation.z()};
    for (int k = 0; k < 7; ++k) p[i][k] = values[k];
  }
  archive.write("poses", poses);
}

FrameMatcher FrameMatcher::Load(torch::serialize::InputArchive& archive,
                                const std::string& where,
                                bool need_poses) {
  FrameMatcher matcher;
  try {
    archive.read("images", matcher.images_);
    archive.read("fine_points", matcher.fine_points_);
    archive.read("fine_valid", matcher.fine_valid_);
  } catch (const c10::Error& e) {
    ThrowInputError("{}: the training frames for matching are incomplete ({})",
                    where,
                    e.what_without_backtrace());
  }
  const torch::Tensor& images = matcher.images_;
  const bool shaped = images.scalar_type() == torch::kUInt8 && images.dim() == 4 &&
                      images.size(0) > 0 && images.size(3) == 3 && images.size(1) % kMapCell == 0 &&
                      images.size(2) % kMapCell == 0 && images.size(1) > 0 && images.size(2) > 0;
  PC_CHECK_INPUT(shaped, "{}: the training frames for matching are not [N, H, W, 3] bytes", where);
  const int64_t n = images.size(0);
  const int64_t h = images.size(1) / kFine;
  const int64_t w = images.size(2) / kFine;
  const bool fits = matcher.fine_points_.scalar_type() == torch::kFloat32 &&
                    matcher.fine_points_.sizes() == torch::IntArrayRef({n, h, w, 3}) &&
                    matcher.fine_valid_.scalar_type() == torch::kUInt8 &&
                    matcher.fine_valid_.sizes() == torch::IntArrayRef({n, h, w});
  PC_CHECK_INPUT(fits, "{}: the training frames' fine points do not fit their images", where);
  matcher.height_ = static_cast<int>(images.size(1));
  matcher.width_ = static_cast<int>(images.size(2));
  matcher.images_ = matcher.images_.contiguous();
  matcher.fine_points_ = matcher.fine_points_.contiguous();
  matcher.fine_valid_ = matcher.fine_valid_.contiguous();
  torch::Tensor poses;
  try {
    archive.read("poses", poses);
  } catch (const c10::Error&) {
    PC_CHECK_INPUT(!need_poses, "{}: the training frames' poses are missing", where);
  }
  if (poses.defined()) {
    PC_CHECK_INPUT(poses.dim() == 2 && poses.size(0) == n && poses.size(1) == 7,
                   "{}: the training frames' poses are not [{}, 7]",
                   where,
                   n);
    poses = poses.to(torch::kFloat64).contiguous();
    const auto p = poses.accessor<double, 2>();
    for (int64_t i = 0; i < n; ++i) {
      Pose pose;
      pose.translation = Eigen::Vector3d(p[i][0], p[i][1], p[i][2]);
      const Eigen::Quaterniond q(p[i][3], p[i][4], p[i][5], p[i][6]);
      PC_CHECK_INPUT(pose.translation.allFinite() && std::isfinite(q.norm()) && q.norm() > 0.5,
                     "{}: training frame {}'s pose is not finite",
                     where,
                     i);
      pose.rotation = q.normalized();
      matcher.poses_.push_back(pose);
    }
  }
  return matcher;
}

}  // namespace posecompass::internal
