// The image regressor's libtorch parts: the built-in backbone, the head and
// either backbone behind one interface (the 6-D rotation, the loss and the
// image batches both kinds use are in common/torch_training.h). Internal to
// the regressor module (only its .cc files include this header, so libtorch
// stays out of the rest).
#pragma once

#include <torch/script.h>
#include <torch/torch.h>

#include <string>
#include <utility>
#include <vector>

#include "posecompass/regressor/common/torch_training.h"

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

}  // namespace posecompass::internal
