// Syn2real alignment of a render folder (DESIGN §6): every render is matched to
// its nearest real training image under the hybrid pose distance and aligned to
// it (or, for `learned`, by a network trained on the scene's own pairs).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "posecompass/align/neural_alignment.h"
#include "posecompass/io/dataset.h"

namespace posecompass {

enum class AlignMethod {
  kNone,       // copy the renders unchanged
  kReinhard,   // Lab mean / std of the nearest real image
  kHistogram,  // per-channel histogram of the nearest real image
  kLearned,    // a residual CNN trained on (render at a training pose -> real image)
  kModel,      // a TorchScript module (render, nearest real) -> aligned
};

// "none", "reinhard", "histogram", "learned", "model": the one place these names
// live. Parsing throws InputError (prefixed with `where` when given) for any other name.
std::string_view AlignMethodName(AlignMethod method);
AlignMethod ParseAlignMethod(std::string_view name, std::string_view where = {});
std::vector<std::string> AlignMethodNames();

struct AlignOptions {
  AlignMethod method = AlignMethod::kReinhard;
  std::filesystem::path model;             // kModel: the TorchScript file
  std::filesystem::path splat;             // kLearned: the 3DGS scene (PLY, .splat, .spz)
  std::filesystem::path splat_from_world;  // kLearned: 4x4 similarity file; empty = identity
  bool drop_invalid = false;               // kLearned: skip Gaussians holding NaN/Inf
  std::filesystem::path
      camera;  // kLearned: camera.json or a dataset with intrinsics (scaled to the renders' size)
  double lambda = 1.0;  // rotation weight (per radian) of the nearest-real distance
  int max_pairs = 200;  // kLearned: training frames rendered, evenly spaced (>= kMinPairs)
  LearnedAlignmentOptions learned;

  // The fewest pairs `learned` trains on (one is held out).
  static constexpr int kMinPairs = 2;

  // Throws InputError when a method lacks its file or a value is out of range.
  void Check() const;
};

struct AlignSummary {
  AlignMethod method = AlignMethod::kNone;
  int images = 0;      // renders aligned
  int references = 0;  // distinct real images used as nearest references
  std::optional<LearnedAlignmentSummary> learned;
  double seconds = 0.0;

  // One line for the log, with the held-out figures for `learned`.
  std::string Report() const;
};

// Aligns every image of the render folder `renders` (any dataset: a folder with
// poses.csv holding an image column, as `render` writes) to `real`'s training
// frames and writes `out`: the aligned PNGs at the same relative paths,
// poses.csv (name, pose, image, reference = the nearest real frame's name),
// camera.json when the renders have one, and alignment.json (the summary).
AlignSummary AlignRenderFolder(const std::filesystem::path& renders,
                               const Dataset& real,
                               const std::filesystem::path& out,
                               const AlignOptions& options);

}  // namespace posecompass
