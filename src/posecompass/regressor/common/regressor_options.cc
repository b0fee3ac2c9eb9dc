#include "posecompass/regressor/common/regressor_options.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <thread>

#include "posecompass/util/error.h"

namespace posecompass {

std::string_view BackboneKindName(BackboneKind kind) {
  switch (kind) {
    case BackboneKind::kBuiltin:
      return "builtin";
    case BackboneKind::kTorchScript:
      return "torchscript";
  }
  return "builtin";
}

BackboneKind ParseBackboneKind(std::string_view name) {
  if (name == "builtin") return BackboneKind::kBuiltin;
  if (name == "torchscript") return BackboneKind::kTorchScript;
  ThrowInputError("unknown backbone kind '{}' (expected builtin or torchscript)", name);
}

std::string_view RegressorKindName(RegressorKind kind) {
  return kind == RegressorKind::kMapRelative ? "map-relative" : "image";
}

RegressorKind ParseRegressorKind(std::string_view name, std::string_view where) {
  if (name == "image") return RegressorKind::kImage;
  if (name == "map-relative") return RegressorKind::kMapRelative;
  ThrowInputError("{}: unknown regressor '{}' (expected image or map-relative)", where, name);
}

std::string_view CoordinateSourceName(CoordinateSource source) {
  return source == CoordinateSource::kPatchIndex ? "patch-index" : "network";
}

CoordinateSource ParseCoordinateSource(std::string_view name, std::string_view where) {
  if (name == "network") return CoordinateSource::kNetwork;
  if (name == "patch-index") return CoordinateSource::kPatchIndex;
  ThrowInputError(
      "{}: unknown coordinate source '{}' (expected network or patch-index)", where, name);
}

std::string_view AdaptModeName(AdaptMode mode) {
  switch (mode) {
    case AdaptMode::kFrames:
      return "frames";
    case AdaptMode::kMap:
      return "map";
    case AdaptMode::kHead:
      break;
  }
  return "head";
}

AdaptMode ParseAdaptMode(std::string_view name, std::string_view where) {
  if (name == "head") return AdaptMode::kHead;
  if (name == "frames") return AdaptMode::kFrames;
  if (name == "map") return AdaptMode::kMap;
  ThrowInputError("{}: unknown adapt mode '{}' (expected head, frames or map)", where, name);
}

std::string_view PoseChoiceName(PoseChoice choice) {
  return choice == PoseChoice::kSupported ? "supported" : "head";
}

PoseChoice ParsePoseChoice(std::string_view name, std::string_view where) {
  if (name == "head") return PoseChoice::kHead;
  if (name == "supported") return PoseChoice::kSupported;
  ThrowInputError("{}: unknown pose choice '{}' (expected head or supported)", where, name);
}

TrainOptions MapAdaptCoordinateDefaults() {
  TrainOptions options = CoordinateTrainingDefaults();
  options.epochs = 0;
  options.learning_rate = 5e-4;
  return options;
}

CellRefineOptions MapAdaptRefineDefaults() {
  CellRefineOptions options;
  options.epochs = 10;
  return options;
}

void MapAdaptOptions::Check() const {
  // Zero whole-network epochs is allowed here (TrainOptions::Check asks for one).
  TrainOptions checked = coordinates;
  checked.epochs = std::max(1, checked.epochs);
  PC_CHECK_INPUT(
      coordinates.epochs >= 0, "adapt coordinate epochs {} must be >= 0", coordinates.epochs);
  checked.Check();
  refine.Check();
}

FrameRefineOptions FrameRefineOptions::Off() {
  FrameRefineOptions options;
  options.frames = 0;
  return options;
}

void FrameRefineOptions::Check() const {
  PC_CHECK_INPUT(frames >= 0 && frames <= kMaxFrames,
                 "refine frames {} must be in [0, {}]",
                 frames,
                 kMaxFrames);
  PC_CHECK_INPUT(reach >= 1 && reach <= 64, "refine reach {} must be in [1, 64] pixels", reach);
  PC_CHECK_INPUT(rounds >= 1 && rounds <= 10, "refine rounds {} must be in [1, 10]", rounds);
  PC_CHECK_INPUT(std::isfinite(metres_per_radian) && metres_per_radian >= 0,
                 "refine metres per radian {} must be finite and >= 0",
                 metres_per_radian);
}

void ModelOptions::Check() const {
  PC_CHECK_INPUT(input_width >= 8 && input_height >= 8 && input_width <= kMaxInputSide &&
                     input_height <= kMaxInputSide,
                 "input size {}x{}: each side must be in [8, {}] pixels",
                 input_width,
                 input_height,
                 kMaxInputSide);
  PC_CHECK_INPUT(head_hidden >= 1 && head_hidden <= kMaxHeadHidden,
                 "head hidden width {} must be in [1, {}]",
                 head_hidden,
                 kMaxHeadHidden);
}

void TrainOptions::Check() const {
  PC_CHECK_INPUT(epochs >= 1, "epochs {} must be at least 1", epochs);
  PC_CHECK_INPUT(batch_size >= 1, "batch size {} must be at least 1", batch_size);
  PC_CHECK_INPUT(std::isfinite(learning_rate) && learning_rate > 0,
                 "learning rate {} must be positive",
                 learning_rate);
  PC_CHECK_INPUT(std::isfinite(weight_decay) && weight_decay >= 0,
                 "weight decay {} must be non-negative",
                 weight_decay);
  for (const double jitter : {jitter_brightness, jitter_contrast, jitter_saturation}) {
    PC_CHECK_INPUT(std::isfinite(jitter) && jitter >= 0 && jitter < 1,
                   "colour jitter {} must be in [0, 1)",
                   jitter);
  }
  PC_CHECK_INPUT(threads >= 0, "threads {} must be non-negative (0 = all cores)", threads);
}

TrainOptions FinetuneDefaults() {
  TrainOptions options;
  options.epochs = 5;
  options.learning_rate = 1e-4;
  options.augment = false;
  return options;
}

TrainOptions CoordinateTrainingDefaults() {
  TrainOptions options;
  options.epochs = 40;
  options.batch_size = 8;
  options.learning_rate = 2e-3;
  options.augment = false;
  return options;
}

void CellRefineOptions::Check() const {
  PC_CHECK_INPUT(epochs >= 0, "coordinate refine epochs {} must be >= 0", epochs);
  PC_CHECK_INPUT(std::isfinite(learning_rate) && learning_rate > 0,
                 "coordinate refine learning rate {} must be positive",
                 learning_rate);
  PC_CHECK_INPUT(batch_cells >= 1, "coordinate refine batch {} must be >= 1", batch_cells);
}

void MapTrainingOptions::Check() const {
  PC_CHECK_INPUT(
      width >= kMinWidth, "coordinate network width {} must be at least {}", width, kMinWidth);
  training.Check();
  refine.Check();
  frame_refine.Check();
}

void OutOfFoldOptions::Check() const {
  PC_CHECK_INPUT(folds >= 2, "out-of-fold needs at least 2 folds, got {}", folds);
  PC_CHECK_INPUT(block_size >= 1, "fold block size {} must be at least 1", block_size);
}

int ResolveThreads(int threads) {
  if (threads > 0) return threads;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

}  // namespace posecompass
