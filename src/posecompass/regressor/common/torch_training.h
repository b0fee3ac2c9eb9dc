// The libtorch parts both regressor kinds share: the 6-D rotation, the pose
// loss, image batches with their colour jitter, seeded permutations and the
// raw bytes of a tensor. Internal to the regressor modules (only their .cc
// files include this header, so libtorch stays out of the rest).
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <random>
#include <vector>

#include "posecompass/regressor/common/image_cache.h"
#include "posecompass/regressor/common/regressor_options.h"

namespace posecompass::internal {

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

// The settings of CosineAdam.
struct CosineAdamOptions {
  double learning_rate = 1e-3;  // at the first step, cosine-decayed towards 0
  double weight_decay = 0.0;
  long long total_steps = 1;  // the steps the decay spans
  // Skip the step of a loss that is not finite, and zero non-finite gradient
  // entries (an SVD of a near-degenerate fit) before each step.
  bool skip_non_finite = false;
};

// Adam with a cosine schedule: step s (0-based) runs at
// learning_rate * (1 + cos(pi s / total_steps)) / 2. One Step() per batch.
class CosineAdam {
 public:
  CosineAdam(std::vector<torch::Tensor> parameters, const CosineAdamOptions& options);
  // Sets the rate of the next step, then zero_grad, backward and the Adam
  // update on `loss` (skipped when it is not finite and the options say so;
  // the step still counts). Returns the loss.
  double Step(const torch::Tensor& loss);

 private:
  CosineAdamOptions options_;
  torch::optim::Adam adam_;
  long long step_ = 0;
};

// Torch's intra-op thread count (process-wide) set to ResolveThreads(threads)
// for a scope, and the previous count restored at its end: what a const
// method uses so that it leaves torch's global state as it found it.
class ScopedTorchThreads {
 public:
  explicit ScopedTorchThreads(int threads);
  ~ScopedTorchThreads();
  ScopedTorchThreads(const ScopedTorchThreads&) = delete;
  ScopedTorchThreads& operator=(const ScopedTorchThreads&) = delete;

 private:
  int previous_;
};

// Torch's global CPU generator seeded for a scope (a module's initialisation
// draws from it, as torch::manual_seed(seed) would make it), and its previous
// state restored at the scope's end.
class ScopedTorchSeed {
 public:
  explicit ScopedTorchSeed(std::uint64_t seed);
  ~ScopedTorchSeed();
  ScopedTorchSeed(const ScopedTorchSeed&) = delete;
  ScopedTorchSeed& operator=(const ScopedTorchSeed&) = delete;

 private:
  torch::Tensor previous_;  // the generator's state
};

// Raw bytes of a (contiguous copy of a) CPU tensor.
std::vector<std::uint8_t> TensorBytes(const torch::Tensor& tensor);

}  // namespace posecompass::internal
