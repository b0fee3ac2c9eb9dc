#include "posecompass/regressor/map_relative/map_network.h"

#include <Eigen/Core>
#include <cmath>
#include <random>

#include "posecompass/pnp/pnp.h"
#include "posecompass/regressor/common/torch_training.h"
#include "posecompass/util/error.h"

namespace posecompass::internal {

namespace nn = torch::nn;
namespace F = torch::nn::functional;

namespace {

constexpr int64_t kContextCols = 4;  // the global context's pooled grid
constexpr int64_t kContextRows = 3;

void AddConv(nn::Sequential& layers, int in, int out, int stride, int dilation = 1) {
  layers->push_back(nn::Conv2d(nn::Conv2dOptions(in, out, 3)
                                   .stride(stride)
                                   .padding(dilation)
                                   .dilation(dilation)
                                   .bias(false)));
  layers->push_back(nn::BatchNorm2d(out));
  layers->push_back(nn::ReLU(nn::ReLUOptions(true)));
}

// Rotation closest to the map H = sum w p x^T taking p to x (Kabsch): [B, 3, 3].
torch::Tensor Procrustes(const torch::Tensor& h) {
  const auto [u, s, vh] = torch::linalg::svd(h, /*full_matrices=*/false, c10::nullopt);
  const torch::Tensor v = vh.transpose(1, 2);
  const torch::Tensor ut = u.transpose(1, 2);
  const torch::Tensor det = torch::det(v.matmul(ut));
  const torch::Tensor ones = torch::ones({h.size(0), 2}, h.options());
  const torch::Tensor diagonal = torch::diag_embed(torch::cat({ones, det.unsqueeze(1)}, 1));
  return v.matmul(diagonal).matmul(ut);
}

// Camera centre [B, 3] from world points x [B, N, 3], world-frame unit rays u
// [B, N, 3] and weights w [B, N, 1]: argmin_c sum w |(I - u u^T)(x - c)|^2.
torch::Tensor RayIntersection(const torch::Tensor& x,
                              const torch::Tensor& u,
                              const torch::Tensor& w) {
  const torch::Tensor eye = torch::eye(3, x.options());
  const torch::Tensor projector = eye - u.unsqueeze(3) * u.unsqueeze(2);  // [B, N, 3, 3]
  const torch::Tensor weighted = w.unsqueeze(3) * projector;
  const torch::Tensor a = weighted.sum(1) + 1e-6 * eye;
  const torch::Tensor b = weighted.matmul(x.unsqueeze(3)).sum(1);  // [B, 3, 1]
  return torch::linalg::solve(a, b, /*left=*/true).squeeze(2);
}

// [B, R, C, K] -> [B, (R/2)(C/2), 4, K]: 2x2 blocks of a grid padded to even sides.
torch::Tensor Blocks(const torch::Tensor& grid) {
  const int64_t batch = grid.size(0);
  const int64_t rows = grid.size(1);
  const int64_t cols = grid.size(2);
  const int64_t k = grid.size(3);
  const torch::Tensor padded = F::pad(grid, F::PadFuncOptions({0, 0, 0, cols % 2, 0, rows % 2}));
  const int64_t pr = padded.size(1) / 2;
  const int64_t pc = padded.size(2) / 2;
  return padded.view({batch, pr, 2, pc, 2, k})
      .permute({0, 1, 3, 2, 4, 5})
      .reshape({batch, pr * pc, 4, k});
}

}  // namespace

SceneCoordinateNetImpl::SceneCoordinateNetImpl(int width) {
  AddConv(stem_, 3, 32, 2);
  AddConv(stem_, 32, 64, 2);
  AddConv(stem_, 64, 64, 1);
  AddConv(stem_, 64, width, 2);
  register_module("stem", stem_);
  for (const int dilation : {1, 2, 4, 1}) {
    nn::Sequential block;
    AddConv(block, width, width, 1, dilation);
    block->push_back(nn::Conv2d(nn::Conv2dOptions(width, width, 3).padding(1).bias(false)));
    block->push_back(nn::BatchNorm2d(width));
    blocks_->push_back(block);
  }
  register_module("blocks", blocks_);
  context_->push_back(nn::Linear(width * kContextCols * kContextRows, 256));
  context_->push_back(nn::ReLU(nn::ReLUOptions(true)));
  context_->push_back(nn::Linear(256, 2 * width));
  register_module("context", context_);
  output_->push_back(nn::Conv2d(nn::Conv2dOptions(width + 2, 2 * width, 1)));
  output_->push_back(nn::ReLU(nn::ReLUOptions(true)));
  output_->push_back(nn::Conv2d(nn::Conv2dOptions(2 * width, width, 1)));
  output_->push_back(nn::ReLU(nn::ReLUOptions(true)));
  output_->push_back(nn::Conv2d(nn::Conv2dOptions(width, 3, 1)));
  register_module("output", output_);
}

torch::Tensor SceneCoordinateNetImpl::forward(const torch::Tensor& images) {
  return Output(Features(images));
}

torch::Tensor SceneCoordinateNetImpl::Output(const torch::Tensor& features) {
  return output_->forward(features);
}

torch::Tensor SceneCoordinateNetImpl::Features(const torch::Tensor& images) {
  const torch::Tensor mean = images.mean({2, 3}, /*keepdim=*/true);
  const torch::Tensor std = images.std({2, 3}, /*unbiased=*/true, /*keepdim=*/true) + 1e-3;
  torch::Tensor x = stem_->forward((images - mean) / std);
  for (const auto& block : *blocks_) {
    x = torch::relu(x + block->as<nn::Sequential>()->forward(x));
  }
  const int64_t batch = x.size(0);
  const int64_t width = x.size(1);
  const int64_t rows = x.size(2);
  const int64_t cols = x.size(3);
  const torch::Tensor pooled =
      F::adaptive_avg_pool2d(x, F::AdaptiveAvgPool2dFuncOptions({kContextRows, kContextCols}));
  const torch::Tensor film = context_->forward(pooled.flatten(1)).view({batch, 2 * width, 1, 1});
  x = torch::relu(x * (1 + film.slice(1, 0, width)) + film.slice(1, width, 2 * width));
  const torch::Tensor u = torch::linspace(-1, 1, cols, x.options())
                              .view({1, 1, 1, cols})
                              .expand({batch, 1, rows, cols});
  const torch::Tensor v = torch::linspace(-1, 1, rows, x.options())
                              .view({1, 1, rows, 1})
                              .expand({batch, 1, rows, cols});
  return torch::cat({x, u, v}, 1);
}

torch::Tensor CellRays(const Intrinsics& camera, int cols, int rows, int cell) {
  torch::Tensor rays = torch::empty({static_cast<int64_t>(rows) * cols, 3}, torch::kFloat32);
  auto r = rays.accessor<float, 2>();
  for (int row = 0; row < rows; ++row) {
    for (int col = 0; col < cols; ++col) {
      const Eigen::Vector3d ray = Eigen::Vector3d((cell * col + 0.5 * cell - camera.cx) / camera.fx,
                                                  (cell * row + 0.5 * cell - camera.cy) / camera.fy,
                                                  1.0)
                                      .normalized();
      const int64_t i = static_cast<int64_t>(row) * cols + col;
      for (int k = 0; k < 3; ++k) r[i][k] = static_cast<float>(ray[k]);
    }
  }
  return rays;
}

std::vector<PnpResult> SolveStartPoses(const std::vector<CoordinateMap>& maps,
                                       const std::vector<Intrinsics>& cameras) {
  PC_ASSERT(maps.size() == cameras.size(), "{} maps, {} cameras", maps.size(), cameras.size());
  std::vector<PnpResult> starts(maps.size());
  // Each solve seeds its own RNG and runs on its thread: the same poses in any order.
  at::parallel_for(0, static_cast<int64_t>(maps.size()), 1, [&](int64_t begin, int64_t end) {
    for (int64_t k = begin; k < end; ++k) {
      const CoordinateMap& map = maps[static_cast<size_t>(k)];
      starts[static_cast<size_t>(k)] = SolvePnpFromCells(
          map.points, map.valid, map.cols, map.rows, cameras[static_cast<size_t>(k)], map.cell);
    }
  });
  return starts;
}

CellBatch MakeCellBatch(const std::vector<const CoordinateMap*>& maps,
                        const std::vector<const Intrinsics*>& cameras,
                        const std::vector<MapFrame>& frames,
                        const std::vector<const PnpResult*>* starts) {
  PC_ASSERT(!maps.empty() && maps.size() == cameras.size() && maps.size() == frames.size() &&
                (starts == nullptr || starts->size() == maps.size()),
            "cell batch of {} maps, {} cameras, {} frames",
            maps.size(),
            cameras.size(),
            frames.size());
  const int64_t batch = static_cast<int64_t>(maps.size());
  const int64_t n = static_cast<int64_t>(maps[0]->size());
  CellBatch cells;
  cells.cols = maps[0]->cols;
  cells.rows = maps[0]->rows;
  cells.points = torch::zeros({batch, n, 3}, torch::kFloat32);
  cells.valid = torch::zeros({batch, n, 1}, torch::kFloat32);
  cells.rays = torch::empty({batch, n, 3}, torch::kFloat32);
  auto p = cells.points.accessor<float, 3>();
  auto v = cells.valid.accessor<float, 3>();
  cells.start_rotation = torch::eye(3, torch::kFloat32).repeat({batch, 1, 1});
  cells.start_centre = torch::zeros({batch, 3}, torch::kFloat32);
  cells.start_found = torch::zeros({batch}, torch::kFloat32);
  auto sr = cells.start_rotation.accessor<float, 3>();
  auto sc = cells.start_centre.accessor<float, 2>();
  auto sf = cells.start_found.accessor<float, 1>();
  const Intrinsics* last_camera = nullptr;
  torch::Tensor rays;
  for (int64_t b = 0; b < batch; ++b) {
    const CoordinateMap& map = *maps[static_cast<size_t>(b)];
    PC_ASSERT(static_cast<int64_t>(map.size()) == n && map.cols == cells.cols,
              "maps of one batch differ in size");
    const MapFrame& frame = frames[static_cast<size_t>(b)];
    const Eigen::Vector3f mean = frame.mean_t.cast<float>();
    const float scale = static_cast<float>(1.0 / frame.sigma_t);
    for (int64_t i = 0; i < n; ++i) {
      if (map.valid[static_cast<size_t>(i)] == 0) continue;
      const Eigen::Vector3f x = (map.points[static_cast<size_t>(i)] - mean) * scale;
      for (int k = 0; k < 3; ++k) p[b][i][k] = x[k];
      v[b][i][0] = 1.0f;
    }
    const Intrinsics* camera = cameras[static_cast<size_t>(b)];
    const PnpResult start =
        starts != nullptr
            ? *(*starts)[static_cast<size_t>(b)]
            : SolvePnpFromCells(map.points, map.valid, map.cols, map.rows, *camera, map.cell);
    if (start.found) {
      const Eigen::Matrix3d rotation = start.world_from_cam.RotationMatrix();
      const Eigen::Vector3d centre =
          (start.world_from_cam.translation - frame.mean_t) / frame.sigma_t;
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) sr[b][r][c] = static_cast<float>(rotation(r, c));
        sc[b][r] = static_cast<float>(centre[r]);
      }
      sf[b] = 1.0f;
    }
    if (camera != last_camera) {
      rays = CellRays(*camera, map.cols, map.rows, map.cell);
      last_camera = camera;
    }
    cells.rays[b].copy_(rays);
  }
  return cells;
}

MapPoseHeadImpl::MapPoseHeadImpl(const MapHeadOptions& options) : options_(options) {
  embed_ = register_module("embed", nn::Linear(4 * 7, options.width));
  nn::TransformerEncoderLayerOptions layer(options.width, options.heads);
  layer.dim_feedforward(2 * options.width).dropout(0.0);
  encoder_ = register_module("encoder",
                             nn::TransformerEncoder(nn::TransformerEncoderOptions(
                                 nn::TransformerEncoderLayer(layer), options.layers)));
  cell_output_ = register_module("cell_output", nn::Linear(options.width, 8));
}

const torch::Tensor& MapPoseHeadImpl::HypothesisCells(int cols, int rows) {
  auto found = hypothesis_cells_.find({cols, rows});
  if (found != hypothesis_cells_.end()) return found->second;
  // Fixed hypothesis subsets (the same for every head reading this grid):
  // one cell from each quadrant of the padded grid, so each subset spans the image.
  const int padded_rows = (rows + 1) / 2 * 2;
  const int padded_cols = (cols + 1) / 2 * 2;
  std::mt19937_64 rng(0x9e3779b97f4a7c15ULL);
  std::vector<int64_t> cells;
  for (int h = 0; h < kHypotheses; ++h) {
    for (int q = 0; q < kCellsPerHypothesis; ++q) {
      const int half_rows = std::max(1, padded_rows / 2);
      const int half_cols = std::max(1, padded_cols / 2);
      const int row = (q / 2) * half_rows + static_cast<int>(UniformIndex(rng, half_rows));
      const int col = (q % 2) * half_cols + static_cast<int>(UniformIndex(rng, half_cols));
      const int token = (row / 2) * (padded_cols / 2) + col / 2;
      cells.push_back(static_cast<int64_t>(token) * 4 + (row % 2) * 2 + col % 2);
    }
  }
  return hypothesis_cells_.emplace(std::make_pair(cols, rows), torch::tensor(cells, torch::kInt64))
      .first->second;
}

std::tuple<torch::Tensor, torch::Tensor, torch::Tensor> MapPoseHeadImpl::StartPose(
    const torch::Tensor& x,
    const torch::Tensor& p,
    const torch::Tensor& ray,
    const torch::Tensor& prior,
    const CellBatch& cells,
    const torch::Tensor& subsets) const {
  // Hypotheses: the weighted Procrustes fit of the camera-frame points
  // (distance * ray) to the world points over each fixed subset of cells.
  // The hypotheses only choose where the rounds start: no gradient (a
  // 4-point fit is often near-degenerate, and its SVD gradient unbounded).
  torch::NoGradGuard no_grad;
  const int64_t batch = x.size(0);
  const int64_t hypotheses = subsets.size(0) / kCellsPerHypothesis;
  const auto gather = [&](const torch::Tensor& t) {
    return t.index_select(1, subsets).view({batch, hypotheses, kCellsPerHypothesis, t.size(2)});
  };
  const torch::Tensor xs = gather(x);
  const torch::Tensor ps = gather(p);
  const torch::Tensor ws = gather(prior);
  const torch::Tensor wsum = ws.sum(2, true);
  const torch::Tensor x_mean = (ws * xs).sum(2, true) / wsum;
  const torch::Tensor p_mean = (ws * ps).sum(2, true) / wsum;
  const torch::Tensor cross =
      ((ps - p_mean) * ws).transpose(2, 3).matmul(xs - x_mean).view({batch * hypotheses, 3, 3});
  torch::Tensor rotations =
      Procrustes(cross + 1e-9 * torch::eye(3, cross.options())).view({batch, hypotheses, 3, 3});
  torch::Tensor centres = x_mean.squeeze(2) - rotations.matmul(p_mean.transpose(2, 3)).squeeze(3);
  // The RANSAC-PnP pose joins as hypothesis 0 where it was found.
  rotations = torch::cat({cells.start_rotation.unsqueeze(1), rotations}, 1);
  centres = torch::cat({cells.start_centre.unsqueeze(1), centres}, 1);
  // Score each by its soft inlier count over all cells; the best starts the
  // re-weighted rounds (the choice carries no gradient, the rounds do).
  torch::Tensor best;
  {
    const torch::Tensor world_rays = torch::einsum("bhij,bmj->bhmi", {rotations, ray});
    const torch::Tensor offsets = x.unsqueeze(1) - centres.unsqueeze(2);
    const torch::Tensor cosine = (world_rays * offsets).sum(3) / (offsets.norm(2, 3) + 1e-8);
    const torch::Tensor chord = 2.0 * (1.0 - cosine);
    const torch::Tensor score =
        (prior.squeeze(2).unsqueeze(1) * (kScoreScale / (kScoreScale + chord))).sum(2);
    const torch::Tensor missing = torch::zeros({batch, hypotheses}, score.options());
    const torch::Tensor penalty =
        torch::cat({(cells.start_found.unsqueeze(1) - 1.0) * 1e9, missing}, 1);
    best = std::get<1>((score + penalty).max(1));
  }
  const torch::Tensor rows_index = torch::arange(batch, torch::kInt64);
  return {rotations.index({rows_index, best}), centres.index({rows_index, best}), best};
}

torch::Tensor MapPoseHeadImpl::CentreWeight(const torch::Tensor& x,
                                            const torch::Tensor& centre,
                                            const torch::Tensor& weight) const {
  if (options_.rounds == HeadRounds::kLine) return weight;
  // A line's squared distance from a centre is the squared sine of the angle
  // at the centre times the point's squared distance: dividing by the latter
  // (from the round's current centre) leaves the angle. Scaled by the
  // weighted mean squared distance, so the weights keep the line version's
  // size, and no point counts as nearer than a tenth of that root mean (a
  // point at the centre would otherwise take all the weight, and one line's
  // projector alone is singular).
  torch::Tensor factor;
  {
    torch::NoGradGuard no_grad;
    const torch::Tensor squared = (x - centre.unsqueeze(1)).pow(2).sum(2, true);
    const torch::Tensor mean =
        (weight * squared).sum(1, true) / (weight.sum(1, true) + 1e-12) + kMinSquaredDistance;
    factor = mean / torch::max(squared, kNearestFraction * mean);
  }
  return weight * factor;
}

HeadOutput MapPoseHeadImpl::forward(const CellBatch& cells) {
  const int64_t batch = cells.points.size(0);
  const int64_t rows = cells.rows;
  const int64_t cols = cells.cols;
  PC_CHECK_INPUT(rows > 0 && cols > 0 && cells.points.size(1) == rows * cols,
                 "a cell batch of a {}x{} grid holds {} cells",
                 cols,
                 rows,
                 cells.points.size(1));
  // Cells in token order: [B, T, 4, 7].
  const torch::Tensor grid =
      torch::cat({cells.points, cells.rays, cells.valid}, 2).view({batch, rows, cols, 7});
  const torch::Tensor blocks = Blocks(grid);
  const int64_t tokens = blocks.size(1);
  torch::Tensor h = embed_->forward(blocks.reshape({batch, tokens, 28}));
  h = encoder_->forward(h.transpose(0, 1)).transpose(0, 1);  // [B, T, width]
  const torch::Tensor out = cell_output_->forward(h);        // [B, T, 8]
  const torch::Tensor distance = F::softplus(out.slice(2, 0, 4)).reshape({batch, tokens * 4, 1});
  const torch::Tensor x = blocks.slice(3, 0, 3).reshape({batch, tokens * 4, 3});
  const torch::Tensor ray = blocks.slice(3, 3, 6).reshape({batch, tokens * 4, 3});
  const torch::Tensor valid = blocks.slice(3, 6, 7).reshape({batch, tokens * 4, 1});
  const torch::Tensor logit = out.slice(2, 4, 8).reshape({batch, tokens * 4, 1});
  const torch::Tensor prior = valid * torch::sigmoid(logit) + 1e-6;

  const torch::Tensor p = distance * ray;
  auto [rotation, centre, start_index] =
      StartPose(x, p, ray, prior, cells, HypothesisCells(cells.cols, cells.rows));
  HeadOutput result;
  result.start_rotation = rotation;
  result.start_centre = centre;
  result.start_is_pnp = (start_index == 0).to(torch::kFloat32);
  torch::Tensor weight = prior;
  for (int iteration = 0; iteration < options_.solver_iterations; ++iteration) {
    // A Cauchy factor of the squared chord between each ray and the direction
    // to its point, its scale halving every round from ~5.7 degrees.
    const double scale = std::max(kFinalScale, kScoreScale * std::pow(0.5, iteration));
    const torch::Tensor world_rays = ray.matmul(rotation.transpose(1, 2));
    const torch::Tensor direction =
        F::normalize(x - centre.unsqueeze(1), F::NormalizeFuncOptions().dim(2).eps(1e-8));
    const torch::Tensor residual = 2.0 * (1.0 - (world_rays * direction).sum(2, true));
    weight = prior * (scale / (scale + residual));
    centre = RayIntersection(x, world_rays, CentreWeight(x, centre, weight));
    const torch::Tensor new_direction =
        F::normalize(x - centre.unsqueeze(1), F::NormalizeFuncOptions().dim(2).eps(1e-8));
    rotation = Procrustes((ray * weight).transpose(1, 2).matmul(new_direction));
  }
  centre =
      RayIntersection(x, ray.matmul(rotation.transpose(1, 2)), CentreWeight(x, centre, weight));
  result.pose = torch::cat({centre, rotation.select(2, 0), rotation.select(2, 1)}, 1);
  result.distance = distance;
  result.inlier_logit = logit;
  result.points = x;
  result.rays = ray;
  result.valid = valid;
  return result;
}

}  // namespace posecompass::internal
