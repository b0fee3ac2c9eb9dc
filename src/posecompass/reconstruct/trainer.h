// 3DGS reconstruction on the CPU (DESIGN §6 "Reconstruction"): graphdeco-
// inria's training recipe on the differentiable rasterizer.
//
// Per iteration: one training view (each epoch a fresh seeded permutation of
// the views), forward, loss 0.8 L1 + 0.2 (1 - SSIM) with graphdeco's SSIM,
// backward, Adam per parameter group, then at the scheduled iterations
// adaptive density control (clone / split / prune) and the opacity reset.
// Every random draw is keyed by (seed, iteration), so a run resumed from a
// checkpoint continues exactly as the uninterrupted one and writes the same
// bytes.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/image/image.h"
#include "posecompass/scene/gaussians.h"

namespace posecompass {

// The recipe. Iteration counts of the schedules are graphdeco's for 30,000
// iterations, scaled by iterations / 30,000 (at least 1).
struct ReconstructOptions {
  int iterations = 6000;
  // The most Gaussians densification may create.
  int max_gaussians = 100000;
  int sh_degree = 3;  // the final degree, reached stepwise (+1 every 1000 scaled)
  double lambda_dssim = 0.2;
  // Learning rates (positions scale with the scene extent and decay
  // exponentially from the first to the second over the run).
  double position_lr_init = 1.6e-4;
  double position_lr_final = 1.6e-6;
  double sh_dc_lr = 2.5e-3;  // the rest of the SH coefficients: / 20
  double opacity_lr = 0.025;
  double scale_lr = 5e-3;
  double rotation_lr = 1e-3;
  // Density control.
  double densify_gradient_threshold = 2e-4;  // mean |dL/d mean2d| in NDC units
  double percent_dense = 0.01;               // clone at most this x extent, else split
  double min_opacity = 0.005;                // pruned below
  double max_screen_radius = 20.0;           // pixels, pruned above after the first reset
  double max_world_scale = 0.1;              // x extent, pruned above after the first reset
  // Adam steps only the Gaussians visible in the iteration's view (their
  // moments and values; the others stay as they are), as gsplat's selective
  // Adam; false steps every Gaussian every iteration, as graphdeco.
  bool visible_adam = false;
  // Linear RGB of the background the renders composite onto.
  std::array<float, 3> background = {0.0f, 0.0f, 0.0f};
  int threads = 0;
  std::uint64_t seed = 0;

  // Throws InputError naming the field of a value out of range.
  void Check() const;
  // The schedule scale iterations / 30000.
  double ScheduleScale() const;
};

// Every field of `options` as `name=value`, in declaration order, numbers
// exact (shortest round trip): the settings a checkpoint records.
std::string SerializeOptions(const ReconstructOptions& options);

// The schedule in iterations (1-based), derived from the options.
struct ReconstructSchedule {
  int sh_interval = 0;       // active SH degree = min(sh_degree, (iteration - 1) / sh_interval)
  int densify_from = 0;      // density control after this iteration...
  int densify_until = 0;     // ... and before this one (also the opacity resets)
  int densify_interval = 0;  // every this many iterations
  int opacity_reset_interval = 0;
  static ReconstructSchedule For(const ReconstructOptions& options);
};

// The training frames: images (all the same size as `camera`) and poses.
struct TrainingViews {
  Intrinsics camera;
  std::vector<Image> images;  // [H, W, 3] linear RGB in [0, 1]
  std::vector<Pose> poses;    // world_from_cam
};

// 1.1 x the largest distance of a camera centre from their mean.
double SceneExtent(const std::vector<Pose>& poses);

// Points to start from: positions and colours in [0, 1].
struct InitialPoints {
  std::vector<float> positions;  // [N, 3]
  std::vector<float> colors;     // [N, 3]
  size_t size() const { return positions.size() / 3; }
};

// `count` points uniform in the volume of the views' frusta between view
// depths near_depth and far_depth (scene units): each a view, a point of the
// image and a depth with density proportional to depth^2, keyed by (seed,
// draw). Colour 0.5 grey.
InitialPoints RandomPointsInFrusta(
    const TrainingViews& views, int count, double near_depth, double far_depth, std::uint64_t seed);

// graphdeco's initial Gaussians from points: SH DC from the colour, the rest
// zero, isotropic log scale from the mean squared distance to the 3 nearest
// neighbours, identity rotation, opacity 0.1.
GaussianScene GaussiansFromPoints(const InitialPoints& points, int sh_degree);

struct IterationStats {
  int iteration = 0;
  double loss = 0;
  double psnr = 0;  // of this iteration's render against its image
  size_t gaussians = 0;
};

// The training state: the Gaussians, Adam's moments and the densification
// statistics. One iteration at a time; checkpoints hold all of it.
class Reconstruction {
 public:
  Reconstruction(const TrainingViews& views,
                 const GaussianScene& initial,
                 const ReconstructOptions& options);
  ~Reconstruction();
  Reconstruction(const Reconstruction&) = delete;
  Reconstruction& operator=(const Reconstruction&) = delete;

  // Runs the next iteration.
  IterationStats Step();
  int iteration() const;  // iterations done
  bool done() const;
  const GaussianScene& scene() const;
  const ReconstructSchedule& schedule() const;

  // Writes the whole state atomically. A checkpoint names the options and the
  // views it was made with; LoadCheckpoint refuses one made with others.
  void SaveCheckpoint(const std::filesystem::path& path) const;
  // Restores a state saved by SaveCheckpoint; throws InputError naming the
  // file if it is truncated or belongs to another run.
  void LoadCheckpoint(const std::filesystem::path& path);

  // Seconds spent per part, summed over the iterations run by this object.
  struct Timing {
    double forward = 0, loss = 0, backward = 0, optimizer = 0, density = 0;
  };
  const Timing& timing() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The whole training run, shared by `posecompass reconstruct` and the run's
// reconstruct stage: resumes from `checkpoint` when it exists (or, with
// restart_foreign, starts over when it belongs to other settings), saves it
// every checkpoint_every iterations (0: never), shows a progress bar with the
// loss and PSNR, logs ten times over the run, calls `on_iteration` (if set)
// after each one, and removes the checkpoint when done. Returns the trained
// Gaussians.
struct TrainingRun {
  std::filesystem::path checkpoint;  // empty: no checkpoints
  int checkpoint_every = 500;
  bool restart_foreign = false;
  std::function<void(const IterationStats&, const Reconstruction&)> on_iteration;
};
GaussianScene RunReconstruction(const TrainingViews& views,
                                const GaussianScene& initial,
                                const ReconstructOptions& options,
                                const TrainingRun& run,
                                Reconstruction::Timing* timing = nullptr);

// The mean PSNR and graphdeco SSIM of the scene's renders (all its SH
// degrees, clamped to [0, 1]) against the views' images; `on_render` (if
// set) sees each view's index and clamped render.
struct ViewQuality {
  double psnr = 0.0;
  double ssim = 0.0;
};
ViewQuality EvaluateViews(const GaussianScene& scene,
                          const TrainingViews& views,
                          const std::array<float, 3>& background,
                          int threads,
                          const std::function<void(size_t, const Image&)>& on_render = {});

// PSNR (data range 1) of `render` clamped to [0, 1] against `target`.
double Psnr(const Image& render, const Image& target);

}  // namespace posecompass
