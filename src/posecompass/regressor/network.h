// The regressor's libtorch parts: the built-in backbone, the head, the 6-D
// rotation, the loss and the image batches. Internal to the regressor module
// (only its .cc files include this header, so libtorch stays out of the rest).
#pragma once

#include <torch/script.h>
#include <torch/torch.h>

#include <cstdint>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "posecompass/regressor/image_cache.h"
#include "posecompass/regressor/regressor_options.h"

namespace posecompass::internal {

// Seven 3x3 conv + batch-norm + ReLU layers (four of them with stride 2), a
// 1x1 conv + batch-norm + ReLU down to 32 channels, an adaptive average pool
// to a 3x4 grid (keeping coarse layout, which a pose needs) and a flatten:
// [B, 3, H, W] -> [B, 32 * 3 * 4]. The narrow feature keeps the head's first
// matrix product small: Debian's libtorch runs it on the reference BLAS.
class BuiltinBackboneImpl : public torch::nn::Module {
 public:
  static constexpr int kFeatureDim = 32 * 3 * 4;
  BuiltinBackboneImpl();
  torch::Tensor forward(const torch::Tensor& images);

 private:
  torch::nn::Sequential layers_;
};
TORCH_MODULE(BuiltinBackbone);

// Linear -> ReLU -> Linear: [B, D] -> [B, 9] (3 normalised translation, then the
// two first rotation columns, 6).
class PoseHeadImpl : public torch::nn::Module {
 public:
  PoseHeadImpl(int feature_dim, int hidden);
  torch::Tensor forward(const torch::Tensor& features);
  // Sets the output bias (9 values), so the untrained head predicts that pose.
  void SetOutputBias(const torch::Tensor& bias);

 private:
  torch::nn::Linear hidden_{nullptr};
  torch::nn::Linear output_{nullptr};
};
TORCH_MODULE(PoseHead);

// Either backbone behind one interface.
class Backbone {
 public:
  static Backbone Builtin();
  // Loads TorchScript bytes; throws InputError naming `source` when they are not a module.
  static Backbone Script(const std::string& bytes, const std::string& source);

  bool is_script() const { return !builtin_; }
  torch::Tensor Forward(const torch::Tensor& images);  // [B, 3, H, W] -> [B, D]
  std::vector<torch::Tensor> Parameters();
  // Parameters then buffers, with their names.
  std::vector<std::pair<std::string, torch::Tensor>> NamedState();
  void SetTraining(bool training);
  void SetRequiresGrad(bool requires_grad);
  // Builtin: the module's state archive; script: the TorchScript bytes.
  void Save(torch::serialize::OutputArchive& archive);
  void LoadBuiltin(torch::serialize::InputArchive& archive);

 private:
  BuiltinBackbone builtin_{nullptr};
  torch::jit::Module script_;
};

// Gram-Schmidt of the 6-D rotation (Zhou et al. 2019): [B, 6] holding the first
// two columns (a1, a2) -> [B, 3, 3] with columns b1, b2, b1 x b2.
torch::Tensor RotationFrom6d(const torch::Tensor& six);

struct PoseLoss {
  torch::Tensor total;        // scalar
  torch::Tensor translation;  // scalar: mean over the batch of sum_k |t_k - t*_k|
  torch::Tensor rotation;     // scalar: mean over the batch of sum_ij |R_ij - R*_ij|
};
// output [B, 9], translation_target [B, 3] (normalised), rotation_target [B, 3, 3].
PoseLoss ComputePoseLoss(const torch::Tensor& output,
                         const torch::Tensor& translation_target,
                         const torch::Tensor& rotation_target);

// Per-image colour jitter factors, each uniform in [1 - x, 1 + x].
struct JitterFactors {
  std::vector<float> brightness, contrast, saturation;  // [B] each
};

// Jitter factors for `count` images from the ranges of `options`.
JitterFactors DrawJitter(std::mt19937_64& rng, size_t count, const TrainOptions& options);

// The images at `indices` as a float batch [B, 3, H, W]: bytes / 255, then the
// jitter (when given), then (x - mean) / std per channel.
torch::Tensor MakeBatch(const ImageCache& images,
                        const std::vector<int>& indices,
                        const std::vector<double>& mean,
                        const std::vector<double>& std,
                        const JitterFactors* jitter);

// A uniform double in [0, 1) and an index in [0, n), the same on every platform.
double UniformDouble(std::mt19937_64& rng);
int UniformIndex(std::mt19937_64& rng, int n);
// A Fisher-Yates permutation of 0..n-1 drawn from rng.
std::vector<int> SeededPermutation(std::mt19937_64& rng, int n);

// Raw bytes of a (contiguous copy of a) CPU tensor.
std::vector<std::uint8_t> TensorBytes(const torch::Tensor& tensor);

}  // namespace posecompass::internal
