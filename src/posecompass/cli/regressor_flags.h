// Flags of the regressor commands (train, finetune, predict), bound to the
// regressor's option structs. Header-only: each command includes it.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "posecompass/regressor/common/regressor_options.h"
#include "posecompass/util/error.h"
#include "posecompass/util/numbers.h"

namespace posecompass {

// --input-size WxH, --backbone, --head-hidden: the shape of a new network.
struct ModelFlags {
  std::string input_size = "128x96";
  std::string backbone;
  ModelOptions options;

  void Add(CLI::App* command) {
    command
        ->add_option("--input-size",
                     input_size,
                     "network input WIDTHxHEIGHT in pixels (images are resized to it and "
                     "must have its aspect ratio)")
        ->capture_default_str();
    command
        ->add_option("--backbone",
                     backbone,
                     "TorchScript file mapping [B,3,H,W] to [B,D] to use instead of the "
                     "built-in CNN")
        ->check(CLI::ExistingFile);
    command->add_option("--head-hidden", options.head_hidden, "width of the head's hidden layer")
        ->capture_default_str();
  }

  // Parses --input-size; throws InputError naming the flag when it is malformed.
  ModelOptions Options() const {
    ModelOptions result = options;
    const size_t x = input_size.find('x');
    PC_CHECK_INPUT(
        x != std::string::npos, "--input-size {}: expected WIDTHxHEIGHT, e.g. 128x96", input_size);
    result.input_width = static_cast<int>(
        ParseIntOrThrow(std::string_view(input_size).substr(0, x), "--input-size width"));
    result.input_height = static_cast<int>(
        ParseIntOrThrow(std::string_view(input_size).substr(x + 1), "--input-size height"));
    result.backbone_script = backbone;
    result.Check();
    return result;
  }
};

// Optimiser, augmentation, seed and threads; `defaults` differ between train
// and finetune (and, through Resolve, between the regressor kinds).
struct TrainingFlags {
  TrainOptions options;

  void Add(CLI::App* command, const TrainOptions& defaults) {
    options = defaults;
    epochs_ = command->add_option("--epochs", options.epochs, "passes over the training images")
                  ->capture_default_str();
    batch_size_ =
        command->add_option("--batch-size", options.batch_size, "images per optimiser step")
            ->capture_default_str();
    learning_rate_ = command
                         ->add_option("--lr",
                                      options.learning_rate,
                                      "Adam learning rate (cosine-decayed to 0 over the epochs)")
                         ->capture_default_str();
    weight_decay_ =
        command->add_option("--weight-decay", options.weight_decay, "Adam L2 weight decay")
            ->capture_default_str();
    augment_ = command
                   ->add_option("--augment",
                                options.augment,
                                "colour jitter (brightness, contrast, saturation; never "
                                "geometric): true or false")
                   ->capture_default_str();
    command
        ->add_option("--seed",
                     options.seed,
                     "seed of initialisation, data order and jitter (same seed and threads "
                     "give the same model)")
        ->capture_default_str();
    command->add_option("--threads", options.threads, "libtorch threads (0 = all cores)")
        ->capture_default_str();
  }

  // `kind_defaults` with the optimiser flags the user gave on the command
  // line (seed and threads always come from the flags): how `train
  // --regressor map-relative` starts from the scene-coordinate network's own
  // defaults, the ones `run` uses, instead of the image kind's.
  TrainOptions Resolve(const TrainOptions& kind_defaults) const {
    TrainOptions resolved = kind_defaults;
    if (epochs_->count() > 0) resolved.epochs = options.epochs;
    if (batch_size_->count() > 0) resolved.batch_size = options.batch_size;
    if (learning_rate_->count() > 0) resolved.learning_rate = options.learning_rate;
    if (weight_decay_->count() > 0) resolved.weight_decay = options.weight_decay;
    if (augment_->count() > 0) resolved.augment = options.augment;
    resolved.seed = options.seed;
    resolved.threads = options.threads;
    return resolved;
  }

 private:
  CLI::Option* epochs_ = nullptr;
  CLI::Option* batch_size_ = nullptr;
  CLI::Option* learning_rate_ = nullptr;
  CLI::Option* weight_decay_ = nullptr;
  CLI::Option* augment_ = nullptr;
};

// --refine-frames N: the map-relative network's maps refined against the
// training frames (FrameRefineOptions; train and demo).
inline void AddRefineFramesOption(CLI::App* command, int* frames) {
  command
      ->add_option("--refine-frames",
                   *frames,
                   "map-relative network: refine each map against this many training frames "
                   "nearest its RANSAC-PnP pose (0: off)")
      ->check(CLI::Range(0, FrameRefineOptions::kMaxFrames))
      ->capture_default_str();
}

}  // namespace posecompass
