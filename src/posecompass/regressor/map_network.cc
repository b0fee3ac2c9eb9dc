#include "posecompass/regressor/map_network.h"

#include <Eigen/Core>

#include "posecompass/util/error.h"

namespace posecompass::internal {

namespace nn = torch::nn;
namespace F = torch::nn::functional;

namespace {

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
  AddConv(layers_, 3, 32, 2);
  AddConv(layers_, 32, 64, 2);
  AddConv(layers_, 64, 64, 1);
  AddConv(layers_, 64, width, 2);
  AddConv(layers_, width, width, 1);
  AddConv(layers_, width, width, 1, /*dilation=*/2);
  layers_->push_back(nn::Conv2d(nn::Conv2dOptions(width, width, 1)));
  layers_->push_back(nn::ReLU(nn::ReLUOptions(true)));
  layers_->push_back(nn::Conv2d(nn::Conv2dOptions(width, 3, 1)));
  register_module("layers", layers_);
}

torch::Tensor SceneCoordinateNetImpl::forward(const torch::Tensor& images) {
  return layers_->forward(images);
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

CellBatch MakeCellBatch(const std::vector<const CoordinateMap*>& maps,
                        const std::vector<const Intrinsics*>& cameras,
                        const std::vector<MapFrame>& frames) {
  PC_ASSERT(!maps.empty() && maps.size() == cameras.size() && maps.size() == frames.size(),
            "cell batch of {} maps, {} cameras, {} frames",
            maps.size(),
            cameras.size(),
            frames.size());
  const int64_t batch = static_cast<int64_t>(maps.size());
  const int64_t n = static_cast<int64_t>(maps[0]->size());
  CellBatch cells;
  cells.points = torch::zeros({batch, n, 3}, torch::kFloat32);
  cells.valid = torch::zeros({batch, n, 1}, torch::kFloat32);
  cells.rays = torch::empty({batch, n, 3}, torch::kFloat32);
  auto p = cells.points.accessor<float, 3>();
  auto v = cells.valid.accessor<float, 3>();
  const Intrinsics* last_camera = nullptr;
  torch::Tensor rays;
  for (int64_t b = 0; b < batch; ++b) {
    const CoordinateMap& map = *maps[static_cast<size_t>(b)];
    PC_ASSERT(static_cast<int64_t>(map.size()) == n, "maps of one batch differ in size");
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

HeadOutput MapPoseHeadImpl::forward(const CellBatch& cells) {
  const int64_t batch = cells.points.size(0);
  const int64_t rows = options_.rows;
  const int64_t cols = options_.cols;
  PC_CHECK_INPUT(cells.points.size(1) == rows * cols,
                 "the pose head reads a {}x{} cell grid, not {} cells",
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

  // Weighted Procrustes of the camera-frame points to the world points.
  const torch::Tensor p = distance * ray;
  const torch::Tensor total = prior.sum(1, true);
  const torch::Tensor x_mean = (prior * x).sum(1, true) / total;
  const torch::Tensor p_mean = (prior * p).sum(1, true) / total;
  torch::Tensor rotation = Procrustes(((p - p_mean) * prior).transpose(1, 2).matmul(x - x_mean));
  torch::Tensor weight = prior;
  torch::Tensor centre;
  for (int iteration = 0;; ++iteration) {
    const torch::Tensor world_rays = ray.matmul(rotation.transpose(1, 2));
    centre = RayIntersection(x, world_rays, weight);
    if (iteration == options_.solver_iterations) break;
    const torch::Tensor direction =
        F::normalize(x - centre.unsqueeze(1), F::NormalizeFuncOptions().dim(2).eps(1e-8));
    // A Cauchy factor of the squared chord between the ray and the direction,
    // its scale shrinking from ~8 to ~2.5 degrees over the rounds.
    const double scale = iteration < options_.solver_iterations / 2 ? 0.02 : 0.002;
    const torch::Tensor residual = 2.0 * (1.0 - (world_rays * direction).sum(2, true));
    weight = prior * (scale / (scale + residual));
    rotation = Procrustes((ray * weight).transpose(1, 2).matmul(direction));
  }
  HeadOutput result;
  result.pose = torch::cat({centre, rotation.select(2, 0), rotation.select(2, 1)}, 1);
  result.distance = distance;
  result.inlier_logit = logit;
  result.points = x;
  result.rays = ray;
  result.valid = valid;
  return result;
}

}  // namespace posecompass::internal
