// The absolute pose regressor of DESIGN §7: a convolutional backbone to a
// feature vector, an MLP head to a normalised translation (3) and a 6-D
// rotation (Gram-Schmidt to a matrix); L1 loss on the normalised translation
// plus L1 on the 9 rotation entries. libtorch stays behind this interface.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "posecompass/geometry/pose.h"
#include "posecompass/regressor/common/image_cache.h"
#include "posecompass/regressor/common/regressor_options.h"
#include "posecompass/regressor/common/training.h"

namespace posecompass {

// What a model file records besides its weights.
struct ModelInfo {
  BackboneKind backbone = BackboneKind::kBuiltin;
  int input_width = 0;  // pixels
  int input_height = 0;
  std::array<double, 3> image_mean{0.485, 0.456, 0.406};  // ImageNet RGB normalisation
  std::array<double, 3> image_std{0.229, 0.224, 0.225};
  Eigen::Vector3d translation_mean = Eigen::Vector3d::Zero();  // metres, world frame
  double sigma_t = 1.0;  // metres (DESIGN §5); the translation target is (t - mean) / sigma_t
  int feature_dim = 0;   // D, the backbone's output width
  int head_hidden = 0;
};

// The raw bytes of one parameter or buffer (for bit-for-bit comparisons).
struct NamedTensorBytes {
  std::string name;
  std::vector<std::uint8_t> bytes;
};

// Thread safety: a const method changes nothing of the object and leaves
// torch's global state as it found it (the thread count it runs with is set
// for the call and restored; Create seeds torch's generator for the call and
// restores its state). Torch's thread count is process-wide, so calls from
// several threads at once are not safe, const or not. Train and FinetuneHead
// set torch's thread count and seed its generator and leave them so.
class PoseRegressor {
 public:
  // A fresh, untrained network. The translation normalisation (mean, sigma_t)
  // comes from `training_poses`, and the head's bias starts at their mean pose.
  // Initialisation draws from `seed`. Throws InputError for sigma_t = 0, a bad
  // TorchScript backbone (missing, not TorchScript, wrong output shape).
  static PoseRegressor Create(const ModelOptions& options,
                              const std::vector<Pose>& training_poses,
                              std::uint64_t seed);
  // Reads a model written by Save(); throws InputError naming the file if it is
  // not a PoseCompass regressor model.
  static PoseRegressor Load(const std::filesystem::path& path);

  PoseRegressor(PoseRegressor&&) noexcept;
  PoseRegressor& operator=(PoseRegressor&&) noexcept;
  ~PoseRegressor();

  // Writes weights and ModelInfo in one file, atomically.
  void Save(const std::filesystem::path& path) const;

  const ModelInfo& info() const;

  // Trains the whole network on images[i] -> poses[i] (world_from_cam).
  TrainSummary Train(const ImageCache& images,
                     const std::vector<Pose>& poses,
                     const TrainOptions& options);
  // Trains the head only: the backbone is frozen (no gradient) and runs in eval
  // mode, so its parameters and batch-norm statistics stay bit for bit. Without
  // augmentation the features are computed once and cached.
  TrainSummary FinetuneHead(const ImageCache& images,
                            const std::vector<Pose>& poses,
                            const TrainOptions& options);

  // world_from_cam for every image (eval mode, batches of 64).
  std::vector<Pose> Predict(const ImageCache& images, int threads = 0) const;

  // Parameters and buffers, in registration order, as bytes.
  std::vector<NamedTensorBytes> BackboneState() const;
  std::vector<NamedTensorBytes> HeadState() const;

  struct Impl;

 private:
  explicit PoseRegressor(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace posecompass
