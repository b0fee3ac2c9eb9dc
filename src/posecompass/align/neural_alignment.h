// Alignment by networks (DESIGN §6): `learned`, a small residual CNN trained
// per scene on (render at a training pose -> its real image) pairs, and
// `model`, a user's TorchScript module (render, nearest real) -> aligned.
// libtorch stays inside neural_alignment.cc.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <vector>

#include "posecompass/image/image.h"

namespace posecompass {

struct LearnedAlignmentOptions {
  int channels = 16;            // width of the hidden conv layers
  int steps = 400;              // Adam steps
  int batch_size = 8;           // crops per step
  int crop = 64;                // square training crop, pixels (clipped to the image)
  double learning_rate = 2e-3;  // Adam, cosine-decayed to 0
  int holdout_every = 5;        // every 5th block of consecutive pairs is held out
  int holdout_block = 10;       // pairs per block
  std::uint64_t seed = 0;       // initialisation, crops and their order
  int threads = 0;              // libtorch threads; 0 = all cores

  void Check() const;
};

// Mean absolute error and PSNR (data range 1) against the real images.
struct AlignmentQuality {
  double l1 = 0.0;
  double psnr_db = 0.0;
};

struct LearnedAlignmentSummary {
  int train_pairs = 0;
  int heldout_pairs = 0;
  AlignmentQuality heldout_before;  // raw renders vs real
  AlignmentQuality heldout_after;   // aligned renders vs real
  double seconds = 0.0;
};

// Quality of `predicted` against `real` (same sizes), averaged over the pairs.
AlignmentQuality MeasureAlignment(const std::vector<Image>& predicted,
                                  const std::vector<Image>& real);

// The `learned` method: out = render + f(render), f three 3x3 conv layers
// (the last initialised to zero, so training starts at the identity), trained
// with an L1 loss on random crops.
class LearnedAlignment {
 public:
  // Trains on renders[i] -> reals[i] (3-channel, same size per pair) except the
  // held-out pairs, on which the summary reports the quality before and after.
  // Throws InputError for fewer than 2 pairs or mismatched sizes.
  static LearnedAlignment Train(const std::vector<Image>& renders,
                                const std::vector<Image>& reals,
                                const LearnedAlignmentOptions& options,
                                LearnedAlignmentSummary* summary);

  LearnedAlignment(LearnedAlignment&&) noexcept;
  LearnedAlignment& operator=(LearnedAlignment&&) noexcept;
  ~LearnedAlignment();

  // The aligned render, clamped to [0, 1].
  Image Apply(const Image& render) const;

  struct Impl;

 private:
  explicit LearnedAlignment(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The `model` method: a TorchScript module whose forward takes the render and
// the nearest real image as [1, 3, H, W] float tensors in [0, 1] and returns the
// aligned render [1, 3, H, W].
class ScriptAlignment {
 public:
  // Throws InputError naming the file if it is not a TorchScript module.
  static ScriptAlignment Load(const std::filesystem::path& path);

  ScriptAlignment(ScriptAlignment&&) noexcept;
  ScriptAlignment& operator=(ScriptAlignment&&) noexcept;
  ~ScriptAlignment();

  // `real` must have the render's size; throws InputError when the module fails
  // or returns another shape. The output is clamped to [0, 1].
  Image Apply(const Image& render, const Image& real) const;

  struct Impl;

 private:
  explicit ScriptAlignment(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace posecompass
