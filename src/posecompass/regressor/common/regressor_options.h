// Options of the pose regressor (DESIGN §7): the network's shape and how it is
// trained and fine-tuned. Plain structs with a Check() each; no libtorch here.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string_view>

namespace posecompass {

// Which network turns an image into a feature vector.
enum class BackboneKind {
  kBuiltin,      // the small strided CNN of network.h
  kTorchScript,  // a user's TorchScript module mapping [B, 3, H, W] to [B, D]
};

// "builtin" / "torchscript": the one place these names live.
std::string_view BackboneKindName(BackboneKind kind);
BackboneKind ParseBackboneKind(std::string_view name);

// Which pose regressor (DESIGN §7): the image APR of pose_regressor.h, or the
// map-relative regressor of map_regressor.h.
enum class RegressorKind {
  kImage,        // image -> CNN features -> MLP head
  kMapRelative,  // image -> scene coordinates -> scene-agnostic pose head
};

// "image" / "map-relative": the one place these names live; `where` prefixes errors.
std::string_view RegressorKindName(RegressorKind kind);
RegressorKind ParseRegressorKind(std::string_view name, std::string_view where);

// Where a map-relative model's coordinate maps come from: the trained
// scene-coordinate network, or a nearest-neighbour index of the training
// frames' patches (regressor/map_relative/patch_index.h; nothing trained).
enum class CoordinateSource { kNetwork, kPatchIndex };
std::string_view CoordinateSourceName(CoordinateSource source);
CoordinateSource ParseCoordinateSource(std::string_view name, std::string_view where);

// How `finetune` adapts a map-relative model to real + synthetic frames
// (DESIGN §7, "Adapting the map-relative model"):
enum class AdaptMode {
  kHead,    // the head on the maps of D_mixed; the maps stay as they were
  kFrames,  // the synthetic frames join the frames the maps are refined against, then the head
  kMap,     // frames, and the scene-coordinate network fine-tuned on D_mixed before the head
};
// "head" / "frames" / "map": the one place these names live; `where` prefixes errors.
std::string_view AdaptModeName(AdaptMode mode);
AdaptMode ParseAdaptMode(std::string_view name, std::string_view where);

// Which pose a map-relative model reports for a frame (MapPredictions::Reported):
enum class PoseChoice {
  kHead,       // the pose head's output
  kSupported,  // the head's or RANSAC-PnP's pose on the same map, whichever the map
               // supports more (MostSupportedPose, pnp/pnp.h: every valid cell weighs the same)
};
// "head" / "supported": the one place these names live; `where` prefixes errors.
std::string_view PoseChoiceName(PoseChoice choice);
PoseChoice ParsePoseChoice(std::string_view name, std::string_view where);

struct ModelOptions {
  // Network input size in pixels; images are resized (area-averaged) to it and
  // must have the same aspect ratio (within 2%).
  int input_width = 128;
  int input_height = 96;
  // Width of the head's hidden layer.
  int head_hidden = 256;
  // Empty: the built-in backbone. Else a TorchScript file whose forward maps
  // [B, 3, H, W] (ImageNet-normalised) to [B, D]; its bytes are stored in the model.
  std::filesystem::path backbone_script;

  static constexpr int kMaxInputSide = 4096;    // pixels, each side (at least 8)
  static constexpr int kMaxHeadHidden = 65536;  // (at least 1)

  // Throws InputError naming the field for sizes out of range.
  void Check() const;
};

struct TrainOptions {
  int epochs = 40;              // passes over the training images
  int batch_size = 32;          // images per optimiser step
  double learning_rate = 1e-3;  // Adam, decayed to 0 by a cosine over the epochs
  double weight_decay = 1e-5;   // Adam's L2 term
  // Colour jitter (never a geometric change, so the pose label stays valid):
  // each image's brightness, contrast and saturation are scaled by a factor
  // drawn uniformly from [1 - x, 1 + x].
  bool augment = true;
  double jitter_brightness = 0.25;
  double jitter_contrast = 0.25;
  double jitter_saturation = 0.25;
  std::uint64_t seed = 0;  // initialisation, data order and jitter
  int threads = 0;         // libtorch intra-op threads; 0 = all cores

  // Throws InputError naming the field for values out of range.
  void Check() const;
};

// The defaults of `finetune`: 5 epochs at a lower learning rate, no jitter (so
// the frozen backbone's features are computed once and cached).
TrainOptions FinetuneDefaults();

// The defaults of the map-relative regressor's scene-coordinate network
// training: small batches (many steps from a few hundred frames), no jitter.
TrainOptions CoordinateTrainingDefaults();

// After the epochs over whole images, the coordinate network's three 1x1
// output layers are refit on the cells of every training frame: the features
// are computed once (inference mode, so the layers fit the features that
// prediction sees, not batch-statistics ones) and the cells drawn in
// shuffled batches across frames, many more steps than the image epochs give.
// Its effect on the demo room is measured in the README ("The map-relative
// regressor"). 0 epochs: no refit.
struct CellRefineOptions {
  int epochs = 60;
  double learning_rate = 3e-3;  // Adam, cosine-decayed to 0
  int batch_cells = 1024;

  void Check() const;
};

// The coordinate network's maps refined against the training frames
// (regressor/map_relative/frame_matcher.h): each map's RANSAC-PnP pose picks the `frames`
// training frames nearest it (distance plus metres_per_radian times the
// rotation angle; a training frame never picks itself); each cell's point is
// projected into every one of them, the cell's 16x16-pixel patch is searched
// (normalised cross-correlation) up to `reach` pixels each way around the
// centre of the cell it lands in, and the best-scoring match's point (that
// frame's splat depth there, below a pixel) replaces the network's. `rounds`
// times, each round's pose from the previous round's map. 0 frames: off.
struct FrameRefineOptions {
  int frames = 5;
  int reach = 8;
  int rounds = 2;
  double metres_per_radian = 0.3;

  static constexpr int kMaxFrames = 1000;  // frames is in [0, kMaxFrames]

  static FrameRefineOptions Off();
  bool enabled() const { return frames > 0; }
  void Check() const;
};

// How the map-relative regressor is trained on a scene (TrainMapRegressor in
// any_regressor.h): the options `train`, `demo` and `run` give it.
struct MapTrainingOptions {
  std::filesystem::path head;  // pretrained head; empty: DefaultHeadPath()
  // The network, or the patch index (nothing trained; the network's options unused).
  CoordinateSource source = CoordinateSource::kNetwork;
  int width = 96;  // coordinate network channels (at least kMinWidth)
  TrainOptions training = CoordinateTrainingDefaults();  // of the coordinate network
  CellRefineOptions refine;  // its output layers refit on cells afterwards
  // The network's maps refined against the training frames (ignored with the patch index).
  FrameRefineOptions frame_refine;

  static constexpr int kMinWidth = 8;

  // Throws InputError naming the option for a value out of range (each part's Check()).
  void Check() const;
};

// The map-relative model's adaptation (MapRegressor::Adapt): the mode, and
// for kMap how much of the scene-coordinate network is trained on D_mixed,
// starting from the baseline's weights. The default refits the output layers
// only (no whole-image epochs): measured in the README, it keeps `--adapt map`
// inside the fine-tune stage's time budget.
TrainOptions MapAdaptCoordinateDefaults();
// The output-layer refit of --adapt map (10 epochs of CellRefineOptions).
CellRefineOptions MapAdaptRefineDefaults();

struct MapAdaptOptions {
  AdaptMode mode = AdaptMode::kHead;
  // kMap: whole-network epochs over D_mixed (0: none, the output-layer refit only).
  TrainOptions coordinates = MapAdaptCoordinateDefaults();
  // kMap: the output layers refit on D_mixed's cells afterwards (CellRefineOptions),
  // from the baseline's weights: 10 epochs, not the baseline's 60, so that a
  // fine-tune stage at N = K = 240 stays near 2 minutes on 2 cores (60 took
  // 248 s at N = K = 120). Chosen on time alone; not tuned on any error.
  CellRefineOptions refine = MapAdaptRefineDefaults();

  // Throws InputError naming the option for a value out of range.
  void Check() const;
};

// Out-of-fold ("zero-shot") predictions for the training frames (DESIGN §7):
// the frames are cut into blocks of `block_size` consecutive frames, block b
// goes to fold b % folds; each fold is predicted by a model trained on the others.
struct OutOfFoldOptions {
  int folds = 5;        // number of models trained
  int block_size = 50;  // consecutive frames held out together (shrunk to fit n / folds)

  void Check() const;
};

// The number of threads `threads` stands for (0 = the hardware concurrency).
int ResolveThreads(int threads);

}  // namespace posecompass
