// The map-relative pose regressor of DESIGN §7 (the CPU analogue of MaRepo):
// a per-scene scene-coordinate network (image -> one world point per 8x8
// cell) and a scene-agnostic pose head (coordinate map -> pose), pretrained on
// procedural rooms (synth/coordinate_maps.h) and fine-tuned per scene with
// the coordinate network frozen. libtorch stays behind this interface.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/pnp/pnp.h"
#include "posecompass/regressor/common/image_cache.h"
#include "posecompass/regressor/common/regressor_options.h"
#include "posecompass/regressor/common/training.h"
#include "posecompass/synth/coordinate_maps.h"

namespace posecompass {

// The normalisation that makes the head scene-agnostic: a world point X is
// read as (X - mean_t) / sigma_t, and the translation is predicted in the
// same units (DESIGN §5's sigma_t over the training centres).
struct MapFrame {
  Eigen::Vector3d mean_t = Eigen::Vector3d::Zero();  // metres, world frame
  double sigma_t = 1.0;                              // metres

  static MapFrame FromPoses(const std::vector<Pose>& training_poses);
};

// How the pose head's re-weighted rounds solve for the camera centre, with
// the rotation held (map_network.h): the weighted least-squares point nearest
// the lines through each cell's point along its world ray.
enum class HeadRounds {
  // Each line weighs its cell's weight: the squared distances in scene units,
  // so a cell's pull grows with its point's squared distance from the camera.
  // Heads written before this option read as kLine.
  kLine,
  // Each line's weight is divided by its point's squared distance from the
  // round's current centre: the squared sine of the angle between ray and
  // point, the residual the rounds' Cauchy factor and RANSAC-PnP measure.
  kAngle,
};
// "line" / "angle": the one place these names live; `where` prefixes errors.
std::string_view HeadRoundsName(HeadRounds rounds);
HeadRounds ParseHeadRounds(std::string_view name, std::string_view where);

// The pose head's shape (see map_network.h for the network it describes).
struct MapHeadOptions {
  int cols = 20;  // the cell grid it reads: a (cols*kMapCell) x (rows*kMapCell) image
  int rows = 15;
  int width = 64;  // token width
  int layers = 3;  // transformer encoder layers
  int heads = 4;
  int solver_iterations = 6;  // re-weighted rounds of the geometric pooling
  HeadRounds rounds = HeadRounds::kAngle;

  void Check() const;
  // Multiply-adds (x2: FLOPs) of one forward pass, for the documentation.
  double FlopsPerSample() const;
};

// The scene-coordinate network's shape.
struct SceneCoordinateOptions {
  int input_width = 160;  // pixels; multiples of kMapCell (the cell grid is 1/kMapCell of it)
  int input_height = 120;
  int width = 96;  // channels at 1/8 resolution
  CoordinateSource source = CoordinateSource::kNetwork;
  // The network's maps refined against the training frames (network only;
  // off here, on in MapTrainingOptions and the pipeline).
  FrameRefineOptions frame_refine = FrameRefineOptions::Off();

  void Check() const;
  // The cell grid of its maps (any grid: the head reads every grid).
  int cols() const { return input_width / kMapCell; }
  int rows() const { return input_height / kMapCell; }
};

// The coordinate network's input for images seen by `camera`: the head's
// pretrained grid (cols*kMapCell x rows*kMapCell) when the camera's aspect is
// within kAspectTolerance of it, else, of the grids (at least 2x2 cells)
// within that tolerance of the camera's aspect, the one whose cell count is
// nearest C*R (for 1920x1080, 23x13 cells; 720x1280, 13x23): the head reads
// any grid. {width, height} in pixels.
std::pair<int, int> MapInputFor(const MapHeadOptions& head, const Intrinsics& camera);

// Errors of head predictions against known poses.
struct HeadErrors {
  int samples = 0;
  double median_translation_sigma = 0;  // |t - t*| / sigma_t
  double median_rotation_deg = 0;
};

// Thread safety: a const method changes nothing of the object and leaves
// torch's global state as it found it (the thread count it runs with is set
// for the call and restored; Create seeds torch's generator for the call and
// restores its state). Torch's thread count is process-wide, so calls from
// several threads at once are not safe, const or not. Train and Pretrain
// set torch's thread count and seed its generator and leave them so.
class MapPoseHeadModel {
 public:
  static MapPoseHeadModel Create(const MapHeadOptions& options, uint64_t seed);
  // A head file written by Save() (kind "map-head"), or the head inside a
  // map-relative model file. Throws InputError naming the file otherwise.
  static MapPoseHeadModel Load(const std::filesystem::path& path);
  MapPoseHeadModel(MapPoseHeadModel&&) noexcept;
  MapPoseHeadModel& operator=(MapPoseHeadModel&&) noexcept;
  ~MapPoseHeadModel();
  MapPoseHeadModel Clone() const;

  void Save(const std::filesystem::path& path) const;
  const MapHeadOptions& options() const;
  // Solves the re-weighted rounds by `rounds` from now on (the weights stay);
  // Save records it.
  void SetRounds(HeadRounds rounds);

  // Poses (world_from_cam) from maps of the head's grid, each seen by
  // cameras[i] (the camera of the cols*8 x rows*8 image), in `frame`.
  // `starts`: the maps' RANSAC-PnP poses (SolvePnpFromCells through the same
  // cameras, as MapRegressor::StartPoses gives them), or null: solved here.
  std::vector<Pose> Predict(const std::vector<CoordinateMap>& maps,
                            const std::vector<Intrinsics>& cameras,
                            const MapFrame& frame,
                            int threads = 0,
                            const std::vector<PnpResult>* starts = nullptr) const;
  // Trains on maps with known poses (today's pose loss plus the per-cell
  // distance and inlier terms); `options.epochs` passes. `starts` as for
  // Predict.
  TrainSummary Train(const std::vector<CoordinateMap>& maps,
                     const std::vector<Intrinsics>& cameras,
                     const std::vector<Pose>& poses,
                     const MapFrame& frame,
                     const TrainOptions& options,
                     const std::vector<PnpResult>* starts = nullptr);

  // Pretraining on procedural scenes (`posecompass pretrain-head`), defined below.
  struct PretrainSummary Pretrain(const struct HeadPretrainOptions& options);

  struct Impl;

 private:
  friend class MapRegressor;
  friend std::vector<struct HeadDiagnosis> DiagnoseHead(const MapPoseHeadModel& head,
                                                        const struct HeadPretrainOptions& options);
  explicit MapPoseHeadModel(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Pretraining of the head on procedural scenes (`posecompass pretrain-head`).
struct HeadPretrainOptions {
  int steps = 6000;             // optimiser steps
  int batch_size = 64;          // samples per step
  int samples_per_scene = 16;   // queries drawn from each generated scene
  double learning_rate = 1e-3;  // Adam, cosine-decayed to 0
  int validation_scenes = 64;   // held-out scenes (seeds disjoint from training)
  int validation_samples_per_scene = 8;
  int validate_every = 500;  // steps
  uint64_t seed = 0;
  int threads = 0;
  // The kinds of generated scene (synth/coordinate_maps.h), taken in turn:
  // training scene i and held-out scene i are of kinds[i % kinds.size()].
  std::vector<SceneKind> kinds = {SceneKind::kRoom};
  // The held-out scenes' cell grid (their images cols*kMapCell x
  // rows*kMapCell); 0 x 0: the head's own grid.
  int validation_cols = 0;
  int validation_rows = 0;

  void Check() const;
};
struct PretrainSummary {
  long long samples = 0;  // training samples drawn
  long long scenes = 0;   // generated training scenes
  double seconds = 0;
  HeadErrors validation;  // on the held-out scenes at the end
};
// The head's errors on the held-out procedural scenes of `options`.
HeadErrors ValidateHead(const MapPoseHeadModel& head, const HeadPretrainOptions& options);
// Where the head's error comes from, on held-out generated scenes of one
// kind (validation_scenes of them, validation_samples_per_scene queries each):
// the head's pose against RANSAC-PnP's on the same maps, the hypothesis its
// re-weighted rounds started from, and the more supported of the head's and
// RANSAC-PnP's poses (PoseSupport, pnp/pnp.h: every valid cell weighs the same).
struct HeadDiagnosis {
  SceneKind kind = SceneKind::kRoom;
  HeadErrors head;          // the head's output
  HeadErrors pnp;           // RANSAC-PnP (a miss: the training centre, identity rotation)
  HeadErrors start;         // the hypothesis the rounds started from
  HeadErrors supported;     // the more supported of head and RANSAC-PnP
  double pnp_found = 0;     // fraction of queries where RANSAC-PnP found a pose
  double start_is_pnp = 0;  // fraction whose rounds started at the RANSAC-PnP pose
  double rounds_worse =
      0;  // fraction where the rounds ended farther (t / sigma_t) than they started
  double supported_is_head = 0;   // fraction where the head's pose is the more supported
  double median_valid_cells = 0;  // valid cells of a query's map
  double median_point_distance =
      0;  // a map's median distance from the camera to its points, sigma_t
};
// One HeadDiagnosis per kind of options.kinds.
std::vector<HeadDiagnosis> DiagnoseHead(const MapPoseHeadModel& head,
                                        const HeadPretrainOptions& options);

// Median errors of `predicted` against `truth` in `frame`'s units.
HeadErrors PoseErrors(const std::vector<Pose>& predicted,
                      const std::vector<Pose>& truth,
                      const MapFrame& frame);

// What a map-relative model file records besides its weights.
struct MapModelInfo {
  SceneCoordinateOptions coordinates;
  MapHeadOptions head;
  MapFrame frame;
  Intrinsics camera;  // at the network's input size
};

// The coordinate map of a depth image (metres, 0 = none) seen from
// world_from_cam through `camera` (the depth image's own camera): per cell the
// median of the valid depths (> 0, finite, alpha >= 0.5 where `alpha` is
// given), back-projected through the cell centre: X = R (d K^-1 [u v 1]) + t.
CoordinateMap CoordinatesFromDepth(const std::vector<float>& depth,
                                   const std::vector<float>* alpha,
                                   const Pose& world_from_cam,
                                   const Intrinsics& camera,
                                   int cell = kMapCell);

// Frames for MapRegressor::Adapt with the splat's depth at their poses as
// their targets, made by the caller as the training frames' are
// (SplatCoordinateTargets of any_regressor.h).
struct TargetFrames {
  ImageCache images;                        // at the network's input size
  std::vector<Pose> poses;                  // world_from_cam, one per image
  std::vector<CoordinateMap> targets;       // cells of kMapCell, one per image (kMap), or none
  std::vector<CoordinateMap> fine_targets;  // cells of 2 px, one per image (kFrames, kMap), or none
};

// What Adapt did, with its timings.
struct AdaptSummary {
  AdaptMode mode = AdaptMode::kHead;
  int frames_added = 0;              // synthetic frames joined to the refinement's frames
  int refinement_frames = 0;         // the refinement's frames afterwards (0: no refinement)
  TrainSummary coordinates;          // kMap: the network's fine-tune (else empty)
  double refine_frames_seconds = 0;  // the kept maps refined
  TrainSummary head;                 // the head's fine-tune (its maps included)
  double seconds = 0;                // all of it
};

// Head and RANSAC-PnP poses from the same maps (MapRegressor::PredictBoth),
// and per frame the one of the two its map supports more.
struct MapPredictions {
  std::vector<Pose> head;
  std::vector<Pose> pnp;
  std::vector<Pose> supported;  // MoreSupportedPoses(maps, head, pnp)
  int pnp_failures = 0;         // frames where PnP found no pose (see PredictPnp)
  int head_supported = 0;       // frames where `supported` is the head's pose

  // head or supported, by `choice`.
  const std::vector<Pose>& Reported(PoseChoice choice) const;
};

// Per frame, the one of a[i] and b[i] that maps[i], seen by cameras[i], supports
// more (MostSupportedPose of pnp/pnp.h; a on a tie); `a_count`, when given,
// gets the number of frames where a[i] was taken. Throws InputError for sizes
// that disagree.
std::vector<Pose> MoreSupportedPoses(const std::vector<CoordinateMap>& maps,
                                     const std::vector<Intrinsics>& cameras,
                                     const std::vector<Pose>& a,
                                     const std::vector<Pose>& b,
                                     int* a_count = nullptr);

// Thread safety: a const method changes nothing of the object and leaves
// torch's global state as it found it (the thread count it runs with is set
// for the call and restored; Create seeds torch's generator for the call and
// restores its state). Torch's thread count is process-wide, so calls from
// several threads at once are not safe, const or not. TrainCoordinates and
// FinetuneHead set torch's thread count and seed its generator and leave
// them so.
class MapRegressor {
 public:
  // A fresh coordinate network (seeded) with `head` and the normalisation of
  // the training poses; `camera` is the dataset's camera (scaled to the input).
  static MapRegressor Create(const SceneCoordinateOptions& options,
                             MapPoseHeadModel head,
                             const std::vector<Pose>& training_poses,
                             const Intrinsics& camera,
                             uint64_t seed);
  // Reads a map-relative model; throws InputError naming the file for another kind.
  static MapRegressor Load(const std::filesystem::path& path);
  MapRegressor(MapRegressor&&) noexcept;
  MapRegressor& operator=(MapRegressor&&) noexcept;
  ~MapRegressor();

  void Save(const std::filesystem::path& path) const;
  const MapModelInfo& info() const;
  MapPoseHeadModel& head();

  // Fits the coordinate network to targets[i] for images[i] (input size):
  // `options.epochs` over the images, then `refine` (CellRefineOptions).
  // With CoordinateSource::kPatchIndex, builds the patch index from them
  // instead (no training; the options are checked but unused), refined below
  // a cell with fine_targets (maps of cell 2, one per image) when given.
  // With the frame refinement on, fine_targets and poses (the images'
  // world_from_cam) are kept for it, and the training frames' refined maps
  // (each against the other frames) computed once and kept.
  TrainSummary TrainCoordinates(const ImageCache& images,
                                const std::vector<CoordinateMap>& targets,
                                const TrainOptions& options,
                                const CellRefineOptions& refine = {},
                                const std::vector<CoordinateMap>& fine_targets = {},
                                const std::vector<Pose>& poses = {});
  // The maps of `images`: the patch index's, or the network's (refined
  // against the training frames when the model does; a training frame gets
  // its kept map).
  std::vector<CoordinateMap> PredictCoordinates(const ImageCache& images, int threads = 0) const;
  // The maps of `images` exactly as PredictCoordinates(before + images)
  // gives them (bit for bit), without computing all of `before`'s: the
  // network runs in batches of a fixed size from the first image, so the
  // images of `before` in the batch `images` begins in are run again with
  // them; the rest of `before` is skipped (the patch index joins all of
  // `before`, whose training frames are only looked up).
  std::vector<CoordinateMap> PredictCoordinatesAfter(const ImageCache& before,
                                                     const ImageCache& images,
                                                     int threads = 0) const;
  // The RANSAC-PnP pose of each map through the model's camera
  // (SolvePnpFromCells): the head's start poses and PredictPnp's poses. The
  // same on any thread count.
  std::vector<PnpResult> StartPoses(const std::vector<CoordinateMap>& maps, int threads = 0) const;
  // Fine-tunes the head on the frozen network's maps of `images`:
  // FinetuneHeadOnMaps of PredictCoordinates and StartPoses.
  TrainSummary FinetuneHead(const ImageCache& images,
                            const std::vector<Pose>& poses,
                            const TrainOptions& options);
  // Fine-tunes the head on maps computed before (PredictCoordinates' of the
  // frames with poses `poses`, their StartPoses in `starts`): the same bytes
  // as FinetuneHead on those frames.
  TrainSummary FinetuneHeadOnMaps(const std::vector<CoordinateMap>& maps,
                                  const std::vector<PnpResult>& starts,
                                  const std::vector<Pose>& poses,
                                  const TrainOptions& options);
  // The adaptation of DESIGN §7 to D_mixed = real + synthetic frames, by
  // `options.mode`:
  //  - kHead: FinetuneHead on D_mixed (the maps as they were);
  //  - kFrames: the synthetic frames (images, poses, fine_targets) join the
  //    frames the maps are refined against (each one's kept map refined against
  //    all others; the real frames keep theirs), then the head; needs refinement;
  //  - kMap: first the scene-coordinate network is fine-tuned on D_mixed
  //    (real.targets and synthetic.targets; options.coordinates epochs, then
  //    options.refine's output-layer refit), then as kFrames but with every
  //    frame's kept map computed again (with the refinement), then the head.
  // frames and map need the coordinate network: a patch-index model is
  // refused (its index keeps only the cells' points, not the frames to
  // rebuild it from). `head` trains the head (FinetuneHead's options); its
  // seed and threads are also the network's fine-tune's.
  // Throws InputError for missing targets or images of another size.
  AdaptSummary Adapt(const TargetFrames& real,
                     const TargetFrames& synthetic,
                     const MapAdaptOptions& options,
                     const TrainOptions& head);
  // Predict and PredictPnp from one computation of the maps and of their
  // RANSAC-PnP poses: PredictFromMaps of PredictCoordinates and StartPoses.
  MapPredictions PredictBoth(const ImageCache& images, int threads = 0) const;
  // Head and RANSAC-PnP poses from maps computed before (PredictCoordinates')
  // and their StartPoses: the same bytes as PredictBoth on those images.
  MapPredictions PredictFromMaps(const std::vector<CoordinateMap>& maps,
                                 const std::vector<PnpResult>& starts,
                                 int threads = 0) const;
  std::vector<Pose> Predict(const ImageCache& images, int threads = 0) const;
  // (Predict, above: the head's poses from PredictCoordinates' maps.)
  // The geometric reference (DESIGN §7): RANSAC-PnP (pnp/pnp.h) on the
  // network's maps. A frame where PnP finds no pose gets the training centre
  // and the identity rotation (a failure, counted in `failures`).
  std::vector<Pose> PredictPnp(const ImageCache& images,
                               int threads = 0,
                               int* failures = nullptr) const;

  struct Impl;

 private:
  explicit MapRegressor(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The median 3D error (metres) of predicted maps against targets over the
// cells valid in both.
double MedianCoordinateError(const std::vector<CoordinateMap>& predicted,
                             const std::vector<CoordinateMap>& targets);

// The kind a model file records ("image", "map-relative", "map-head");
// throws InputError naming the file when it is not a model or names no kind.
std::string ReadModelKind(const std::filesystem::path& path);

}  // namespace posecompass
