#include "posecompass/regressor/common/torch_training.h"

#include <ATen/CPUGeneratorImpl.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace posecompass::internal {

torch::Tensor RotationFrom6d(const torch::Tensor& six) {
  using torch::indexing::Slice;
  const torch::Tensor a1 = six.index({Slice(), Slice(0, 3)});
  const torch::Tensor a2 = six.index({Slice(), Slice(3, 6)});
  const torch::Tensor b1 = a1 / a1.norm(2, 1, true).clamp_min(1e-8);
  torch::Tensor b2 = a2 - (b1 * a2).sum(1, true) * b1;
  b2 = b2 / b2.norm(2, 1, true).clamp_min(1e-8);
  const torch::Tensor b3 = torch::cross(b1, b2, 1);
  return torch::stack({b1, b2, b3}, 2);  // columns
}

PoseLoss ComputePoseLoss(const torch::Tensor& output,
                         const torch::Tensor& translation_target,
                         const torch::Tensor& rotation_target) {
  using torch::indexing::Slice;
  const torch::Tensor translation = output.index({Slice(), Slice(0, 3)});
  const torch::Tensor rotation = RotationFrom6d(output.index({Slice(), Slice(3, 9)}));
  PoseLoss loss;
  loss.translation = (translation - translation_target).abs().sum(1).mean();
  loss.rotation = (rotation - rotation_target).abs().sum({1, 2}).mean();
  loss.total = loss.translation + loss.rotation;
  return loss;
}

torch::Tensor MakeBatch(const ImageCache& images,
                        const std::vector<int>& indices,
                        const std::vector<double>& mean,
                        const std::vector<double>& std,
                        const JitterFactors* jitter) {
  const int64_t batch = static_cast<int64_t>(indices.size());
  torch::Tensor bytes = torch::empty({batch, images.height, images.width, 3}, torch::kUInt8);
  auto* out = bytes.data_ptr<std::uint8_t>();
  for (size_t k = 0; k < indices.size(); ++k) {
    std::copy_n(images.image(static_cast<size_t>(indices[k])),
                images.ImageBytes(),
                out + k * images.ImageBytes());
  }
  torch::Tensor x = bytes.permute({0, 3, 1, 2}).to(torch::kFloat32).div_(255.0f);  // [B, 3, H, W]
  if (jitter != nullptr) {
    const auto factor = [batch](const std::vector<float>& values) {
      return torch::from_blob(const_cast<float*>(values.data()), {batch, 1, 1, 1}, torch::kFloat32)
          .clone();
    };
    // Brightness, then saturation about the luminance, then contrast about the mean luminance.
    x = x * factor(jitter->brightness);
    const torch::Tensor weights = torch::tensor({0.299f, 0.587f, 0.114f}).view({1, 3, 1, 1});
    const torch::Tensor gray = (x * weights).sum(1, true);  // [B, 1, H, W]
    x = gray + factor(jitter->saturation) * (x - gray);
    const torch::Tensor mean_gray = gray.mean({1, 2, 3}, true);  // [B, 1, 1, 1]
    x = (mean_gray + factor(jitter->contrast) * (x - mean_gray)).clamp(0.0, 1.0);
  }
  const torch::Tensor mean_tensor =
      torch::tensor(std::vector<float>(mean.begin(), mean.end())).view({1, 3, 1, 1});
  const torch::Tensor std_tensor =
      torch::tensor(std::vector<float>(std.begin(), std.end())).view({1, 3, 1, 1});
  return ((x - mean_tensor) / std_tensor).contiguous();
}

double UniformDouble(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

int UniformIndex(std::mt19937_64& rng, int n) {
  // A plain modulo is fully specified, unlike std::uniform_int_distribution; its
  // bias is below n / 2^64.
  return static_cast<int>(rng() % static_cast<std::uint64_t>(n));
}

std::vector<int> SeededPermutation(std::mt19937_64& rng, int n) {
  std::vector<int> order(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) order[static_cast<size_t>(i)] = i;
  for (int i = n - 1; i > 0; --i) {
    std::swap(order[static_cast<size_t>(i)], order[static_cast<size_t>(UniformIndex(rng, i + 1))]);
  }
  return order;
}

std::vector<std::uint8_t> TensorBytes(const torch::Tensor& tensor) {
  const torch::Tensor dense = tensor.detach().contiguous().cpu();
  const auto* data = static_cast<const std::uint8_t*>(dense.data_ptr());
  return std::vector<std::uint8_t>(data, data + dense.numel() * dense.element_size());
}

JitterFactors DrawJitter(std::mt19937_64& rng, size_t count, const TrainOptions& options) {
  JitterFactors jitter;
  const auto draw = [&rng](double range) {
    return static_cast<float>(1.0 + range * (2.0 * UniformDouble(rng) - 1.0));
  };
  for (size_t k = 0; k < count; ++k) {
    jitter.brightness.push_back(draw(options.jitter_brightness));
    jitter.contrast.push_back(draw(options.jitter_contrast));
    jitter.saturation.push_back(draw(options.jitter_saturation));
  }
  return jitter;
}

ScopedTorchThreads::ScopedTorchThreads(int threads) : previous_(torch::get_num_threads()) {
  torch::set_num_threads(ResolveThreads(threads));
}

ScopedTorchThreads::~ScopedTorchThreads() { torch::set_num_threads(previous_); }

ScopedTorchSeed::ScopedTorchSeed(std::uint64_t seed) {
  {
    at::Generator generator = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(generator.mutex());
    previous_ = generator.get_state();
  }
  torch::manual_seed(seed);
}

ScopedTorchSeed::~ScopedTorchSeed() {
  at::Generator generator = at::detail::getDefaultCPUGenerator();
  std::lock_guard<std::mutex> lock(generator.mutex());
  generator.set_state(previous_);
}

CosineAdam::CosineAdam(std::vector<torch::Tensor> parameters, const CosineAdamOptions& options)
    : options_(options),
      adam_(std::move(parameters),
            torch::optim::AdamOptions(options.learning_rate).weight_decay(options.weight_decay)) {}

double CosineAdam::Step(const torch::Tensor& loss) {
  const double rate =
      options_.learning_rate * 0.5 *
      (1.0 + std::cos(std::numbers::pi * static_cast<double>(step_) / options_.total_steps));
  ++step_;
  for (auto& group : adam_.param_groups()) {
    static_cast<torch::optim::AdamOptions&>(group.options()).lr(rate);
  }
  const double value = loss.item<double>();
  adam_.zero_grad();
  if (options_.skip_non_finite && !std::isfinite(value)) return value;
  loss.backward();
  if (options_.skip_non_finite) {
    for (auto& group : adam_.param_groups()) {
      for (auto& parameter : group.params()) {
        if (parameter.grad().defined()) parameter.mutable_grad().nan_to_num_(0.0, 0.0, 0.0);
      }
    }
  }
  adam_.step();
  return value;
}

}  // namespace posecompass::internal
