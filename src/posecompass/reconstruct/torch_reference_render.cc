#include "posecompass/reconstruct/torch_reference_render.h"

#include <algorithm>
#include <cstdint>
#include <vector>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

constexpr double kMinAlpha = 1.0 / 255.0;   // skip a pair below this alpha
constexpr double kMaxAlpha = 0.99;          // the cap on one pair's alpha
constexpr double kMinTransmittance = 1e-4;  // stop before T would fall below this
constexpr double kLowPass = 0.3;            // added to Sigma2d's diagonal, pixels^2
constexpr double kMinDepthWeight = 1e-10;   // depth = D / max(1 - T, this)

torch::TensorOptions Doubles() { return torch::TensorOptions().dtype(torch::kFloat64); }

torch::Tensor LeafFrom(const std::vector<float>& values, const std::vector<int64_t>& shape) {
  std::vector<double> copy(values.begin(), values.end());
  return torch::from_blob(copy.data(), shape, Doubles()).clone().requires_grad_(true);
}

torch::Tensor ToTensor(const Eigen::Matrix3d& m) {  // [3, 3]
  torch::Tensor t = torch::empty({3, 3}, Doubles());
  auto a = t.accessor<double, 2>();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) a[r][c] = m(r, c);
  }
  return t;
}

torch::Tensor ToTensor(const Eigen::Vector3d& v) {  // [3]
  return torch::tensor({v.x(), v.y(), v.z()}, Doubles());
}

// `value` where `keep` holds, else the constant `other` (no gradient there).
torch::Tensor Where(const torch::Tensor& keep, const torch::Tensor& value, double other) {
  return torch::where(keep, value, torch::full_like(value, other));
}

// std::clamp(value, -limit, limit) elementwise; the clamped entries are
// constants, so their gradient is zero.
torch::Tensor Clamp(const torch::Tensor& value, double limit) {
  const torch::Tensor v = value.detach();
  return torch::where(v < -limit,
                      torch::full_like(value, -limit),
                      Where(torch::logical_not(v > limit), value, limit));
}

// The rotation matrices of the unit quaternions `q` ([M, 4], w x y z), the
// products written as Eigen's toRotationMatrix() writes them. [M, 3, 3]
torch::Tensor RotationMatrices(const torch::Tensor& q) {
  const torch::Tensor w = q.select(1, 0), x = q.select(1, 1), y = q.select(1, 2),
                      z = q.select(1, 3);
  const torch::Tensor tx = 2 * x, ty = 2 * y, tz = 2 * z;
  const torch::Tensor twx = tx * w, twy = ty * w, twz = tz * w;
  const torch::Tensor txx = tx * x, txy = ty * x, txz = tz * x;
  const torch::Tensor tyy = ty * y, tyz = tz * y, tzz = tz * z;
  return torch::stack({1 - (tyy + tzz),
                       txy - twz,
                       txz + twy,
                       txy + twz,
                       1 - (txx + tzz),
                       tyz - twx,
                       txz - twy,
                       tyz + twx,
                       1 - (txx + tyy)},
                      1)
      .reshape({-1, 3, 3});
}

// normalise(q), or the identity for a zero quaternion (as the reference).
torch::Tensor UnitQuaternions(const torch::Tensor& rotations) {  // [M, 4]
  const torch::Tensor norm = rotations.norm(2, {1}, /*keepdim=*/true);
  const torch::Tensor nonzero = norm.detach() > 0;
  const torch::Tensor unit = rotations / Where(nonzero, norm, 1.0);
  const torch::Tensor identity =
      torch::tensor({1.0, 0.0, 0.0, 0.0}, Doubles()).expand_as(rotations);
  return torch::where(nonzero, unit, identity);
}

// The real SH basis up to `degree` along the unit directions `d` ([M, 3]),
// with the reference's constants and signs. [M, (degree + 1)^2]
torch::Tensor ShBasis(const torch::Tensor& d, int degree) {
  const torch::Tensor x = d.select(1, 0), y = d.select(1, 1), z = d.select(1, 2);
  std::vector<torch::Tensor> basis = {torch::full_like(x, 0.28209479177387814)};
  if (degree >= 1) {
    basis.push_back(-0.4886025119029199 * y);
    basis.push_back(0.4886025119029199 * z);
    basis.push_back(-0.4886025119029199 * x);
  }
  if (degree >= 2) {
    basis.push_back(1.0925484305920792 * x * y);
    basis.push_back(-1.0925484305920792 * y * z);
    basis.push_back(0.31539156525252005 * (2 * z * z - x * x - y * y));
    basis.push_back(-1.0925484305920792 * x * z);
    basis.push_back(0.5462742152960396 * (x * x - y * y));
  }
  if (degree >= 3) {
    basis.push_back(-0.5900435899266435 * y * (3 * x * x - y * y));
    basis.push_back(2.890611442640554 * x * y * z);
    basis.push_back(-0.4570457994644658 * y * (4 * z * z - x * x - y * y));
    basis.push_back(0.3731763325901154 * z * (2 * z * z - 3 * x * x - 3 * y * y));
    basis.push_back(-0.4570457994644658 * x * (4 * z * z - x * x - y * y));
    basis.push_back(1.445305721320277 * z * (x * x - y * y));
    basis.push_back(-0.5900435899266435 * x * (x * x - 3 * y * y));
  }
  return torch::stack(basis, 1);
}

// Per Gaussian, what the blend needs; every tensor is [M] but `color` [M, 3].
struct Splats {
  torch::Tensor mean_x, mean_y;       // mean2d, pixels
  torch::Tensor inv_a, inv_b, inv_c;  // Sigma2d^-1 = [inv_a inv_b; inv_b inv_c]
  torch::Tensor det;                  // det(Sigma2d)
  torch::Tensor opacity;
  torch::Tensor depth;  // view-space z
  torch::Tensor color;  // max(0, SH sum + 0.5)

  Splats Select(const torch::Tensor& rows) const {
    const auto pick = [&](const torch::Tensor& t) { return t.index_select(0, rows); };
    return {pick(mean_x),
            pick(mean_y),
            pick(inv_a),
            pick(inv_b),
            pick(inv_c),
            pick(det),
            pick(opacity),
            pick(depth),
            pick(color)};
  }
};

// Projects the Gaussians `g` that pass the opacity and near-plane culls.
Splats Project(const TorchGaussians& g,
               int sh_degree,
               const Pose& world_from_cam,
               const Intrinsics& camera,
               double near_plane) {
  const Pose cam_from_world = world_from_cam.Inverse();
  const torch::Tensor w = ToTensor(cam_from_world.RotationMatrix());   // [3, 3] cam_from_world
  const torch::Tensor opacity_all = torch::sigmoid(g.opacity_logits);  // [N]
  const torch::Tensor view_all = g.positions.matmul(w.t()) + ToTensor(cam_from_world.translation);
  const torch::Tensor kept =
      ((opacity_all.detach() >= kMinAlpha) & (view_all.detach().select(1, 2) > near_plane))
          .nonzero()
          .squeeze(1);
  const torch::Tensor positions = g.positions.index_select(0, kept);  // [M, 3], world
  const torch::Tensor view = view_all.index_select(0, kept);          // [M, 3], camera frame
  const torch::Tensor x = view.select(1, 0), y = view.select(1, 1), z = view.select(1, 2);

  // Sigma = R S^2 R^T = (R S)(R S)^T, then Sigma2d = J W Sigma W^T J^T + 0.3 I.
  const torch::Tensor rs =
      RotationMatrices(UnitQuaternions(g.rotations.index_select(0, kept))) *
      torch::exp(g.log_scales.index_select(0, kept)).unsqueeze(1);  // [M, 3, 3]
  const torch::Tensor sigma_cam = w.matmul(rs).matmul(rs.transpose(1, 2)).matmul(w.t());
  const double limit_x = 1.3 * camera.width / (2.0 * camera.fx);
  const double limit_y = 1.3 * camera.height / (2.0 * camera.fy);
  const torch::Tensor zero = torch::zeros_like(z);
  const torch::Tensor jacobian = torch::stack({camera.fx / z,
                                               zero,
                                               -camera.fx * Clamp(x / z, limit_x) / z,
                                               zero,
                                               camera.fy / z,
                                               -camera.fy * Clamp(y / z, limit_y) / z},
                                              1)
                                     .reshape({-1, 2, 3});
  const torch::Tensor cov = jacobian.matmul(sigma_cam).matmul(jacobian.transpose(1, 2));
  const torch::Tensor a = cov.select(1, 0).select(1, 0) + kLowPass;
  const torch::Tensor b = cov.select(1, 0).select(1, 1);
  const torch::Tensor c = cov.select(1, 1).select(1, 1) + kLowPass;
  const torch::Tensor det = a * c - cov.select(1, 1).select(1, 0) * b;

  // Colour along normalise(mean - camera centre); the gradient flows through it.
  const torch::Tensor ray = positions - ToTensor(world_from_cam.translation);
  const torch::Tensor dir = ray / ray.norm(2, {1}, /*keepdim=*/true);
  const int k = (sh_degree + 1) * (sh_degree + 1);
  const torch::Tensor sh = g.sh.index_select(0, kept).narrow(2, 0, k);  // [M, 3, k]
  const torch::Tensor sum = (sh * ShBasis(dir, sh_degree).unsqueeze(1)).sum(2) + 0.5;

  return {camera.fx * x / z + camera.cx,
          camera.fy * y / z + camera.cy,
          c / det,
          -b / det,
          a / det,
          det,
          opacity_all.index_select(0, kept),
          z,
          Where(sum.detach() > 0, sum, 0.0)};
}

// The rows of the splats with det(Sigma2d) > 0, front to back by depth, ties
// by index.
torch::Tensor BlendOrder(const Splats& splats) {
  const torch::Tensor depth = splats.depth.detach().contiguous();
  const torch::Tensor det = splats.det.detach().contiguous();
  const double* z = depth.data_ptr<double>();
  const double* d = det.data_ptr<double>();
  std::vector<int64_t> rows;
  for (int64_t i = 0; i < depth.size(0); ++i) {
    if (d[i] > 0) rows.push_back(i);
  }
  std::stable_sort(rows.begin(), rows.end(), [&](int64_t i, int64_t j) { return z[i] < z[j]; });
  return torch::tensor(rows, torch::TensorOptions().dtype(torch::kInt64));
}

void CheckShapes(const TorchGaussians& g, int sh_degree) {
  const auto check = [](const torch::Tensor& t,
                        const char* name,
                        const std::vector<int64_t>& shape,
                        const char* shown) {
    PC_CHECK_INPUT(t.defined() && t.scalar_type() == torch::kFloat64 && t.device().is_cpu() &&
                       t.sizes() == torch::IntArrayRef(shape),
                   "TorchGaussians::{}: expected a double CPU tensor of shape {}",
                   name,
                   shown);
  };
  // -1 (never a size) where a tensor is too malformed to read N or K from.
  const int64_t n =
      g.opacity_logits.defined() && g.opacity_logits.dim() == 1 ? g.opacity_logits.size(0) : -1;
  const int64_t k = g.sh.defined() && g.sh.dim() == 3 ? g.sh.size(2) : -1;
  check(g.opacity_logits, "opacity_logits", {n}, "[N]");
  check(g.positions, "positions", {n, 3}, "[N, 3]");
  check(g.log_scales, "log_scales", {n, 3}, "[N, 3]");
  check(g.rotations, "rotations", {n, 4}, "[N, 4]");
  check(g.sh, "sh", {n, 3, k}, "[N, 3, K]");
  int degree = 0;
  while (degree < 3 && (degree + 1) * (degree + 1) < k) ++degree;
  PC_CHECK_INPUT((degree + 1) * (degree + 1) == k,
                 "TorchGaussians::sh: K = {} is not (degree + 1)^2 for a degree 0..3",
                 k);
  PC_CHECK_INPUT(sh_degree >= 0 && sh_degree <= degree,
                 "sh_degree {} is outside 0..{} (the degree of K = {})",
                 sh_degree,
                 degree,
                 k);
}

}  // namespace

TorchGaussians ToTorch(const GaussianScene& scene) {
  const auto n = static_cast<int64_t>(scene.size());
  return {LeafFrom(scene.positions, {n, 3}),
          LeafFrom(scene.log_scales, {n, 3}),
          LeafFrom(scene.rotations, {n, 4}),
          LeafFrom(scene.opacity_logits, {n}),
          LeafFrom(scene.sh, {n, 3, scene.sh_coefficients()})};
}

TorchRender TorchReferenceRender(const TorchGaussians& g,
                                 int sh_degree,
                                 const Pose& world_from_cam,
                                 const Intrinsics& camera,
                                 const std::array<double, 3>& background,
                                 double near_plane) {
  CheckShapes(g, sh_degree);
  const Splats all = Project(g, sh_degree, world_from_cam, camera, near_plane);
  const Splats splats = all.Select(BlendOrder(all));

  // Every (splat, pixel) pair: [M, P] with P = H * W, pixel p = y * W + x.
  const int64_t width = camera.width, height = camera.height;
  const torch::Tensor centre_x = (torch::arange(width, Doubles()) + 0.5).repeat({height});
  const torch::Tensor centre_y = (torch::arange(height, Doubles()) + 0.5).repeat_interleave(width);
  const torch::Tensor dx = splats.mean_x.unsqueeze(1) - centre_x.unsqueeze(0);
  const torch::Tensor dy = splats.mean_y.unsqueeze(1) - centre_y.unsqueeze(0);
  const torch::Tensor power =
      -0.5 * (splats.inv_a.unsqueeze(1) * dx * dx + splats.inv_c.unsqueeze(1) * dy * dy) -
      splats.inv_b.unsqueeze(1) * dx * dy;
  const torch::Tensor raw_alpha = splats.opacity.unsqueeze(1) * torch::exp(power);
  const torch::Tensor alpha = Where(raw_alpha.detach() < kMaxAlpha, raw_alpha, kMaxAlpha);
  const torch::Tensor considered =
      torch::logical_not(power.detach() > 0) & torch::logical_not(alpha.detach() < kMinAlpha);

  // Front to back. `t` carries the gradient; its values decide the stop.
  torch::Tensor t = torch::ones({width * height}, Doubles());
  torch::Tensor color = torch::zeros({3, width * height}, Doubles());
  torch::Tensor depth = torch::zeros({width * height}, Doubles());
  torch::Tensor stopped = torch::zeros({width * height}, torch::kBool);
  for (int64_t i = 0; i < splats.depth.size(0); ++i) {
    const torch::Tensor a_i = alpha[i];
    const torch::Tensor live = considered[i] & torch::logical_not(stopped);
    const torch::Tensor stops_here = live & (t.detach() * (1 - a_i.detach()) < kMinTransmittance);
    stopped = stopped | stops_here;
    const torch::Tensor blended = Where(live & torch::logical_not(stops_here), a_i, 0.0);  // [P]
    color = color + splats.color[i].unsqueeze(1) * (blended * t).unsqueeze(0);
    depth = depth + splats.depth[i] * blended * t;
    t = t * (1 - blended);
  }

  const torch::Tensor weight = 1 - t;
  TorchRender render;
  render.rgb =
      (color +
       torch::tensor({background[0], background[1], background[2]}, Doubles()).unsqueeze(1) *
           t.unsqueeze(0))
          .t()
          .reshape({height, width, 3});
  render.alpha = weight.reshape({height, width});
  render.depth =
      (depth /
       Where(torch::logical_not(weight.detach() < kMinDepthWeight), weight, kMinDepthWeight))
          .reshape({height, width});
  return render;
}

}  // namespace posecompass
