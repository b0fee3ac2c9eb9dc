// The demo's procedural world (DESIGN §8): a room with richly textured,
// repetitive and texture-less surfaces and a few objects, a ground-truth splat,
// hand-held training and test paths, "real" frames rendered from the ground
// truth with camera effects. The splat the method scores and renders with is
// not given: the run reconstructs it from those frames (reconstruct stage).
#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/image/image.h"
#include "posecompass/observability/observability.h"
#include "posecompass/scene/gaussians.h"
#include "posecompass/synth/camera_effects.h"

namespace posecompass {

// How the demo's test split is made.
enum class TestWalk {
  kWalk,  // its own hand-held walk through the room (7-Scenes-like coverage, DESIGN §8)
  kNear,  // the training curve at other points, shifted sideways by test_offset (the old split)
};
// "walk" / "near"; throws InputError naming `field` for another name.
TestWalk ParseTestWalk(const std::string& name, const std::string& field);
const char* TestWalkName(TestWalk walk);

struct DemoSceneOptions {
  int train_frames = 240;
  int test_frames = 60;
  int width = 160;  // frame size, pixels
  int height = 120;
  double spacing = 0.03;                 // Gaussian spacing on the surfaces, metres
  TestWalk test_walk = TestWalk::kWalk;  // the test split's path
  double test_offset = 0.12;  // kNear: distance of the test path from the training path, metres
  CameraEffects effects;
  uint64_t seed = 0;

  void Check() const;
};

struct DemoScene {
  GaussianScene ground_truth;  // the room as it is (makes the frames; the oracle's renders)
  std::vector<Pose> train;     // world_from_cam, OpenCV axes, world z up
  std::vector<Pose> test;
  Intrinsics camera;
};

// Builds the scene (DemoRoom of synth/rooms.h) and the paths (deterministic
// in the seed).
DemoScene BuildDemoScene(const DemoSceneOptions& options);

// The scene's training and test paths alone (cheap: no splat), the same
// poses BuildDemoScene gives.
struct DemoPaths {
  std::vector<Pose> train;  // world_from_cam, OpenCV axes, world z up
  std::vector<Pose> test;
};
DemoPaths BuildDemoPaths(const DemoSceneOptions& options);

struct DemoSceneFiles {
  std::filesystem::path dataset;       // 7-Scenes folder: seq-01 train, seq-02 test
  std::filesystem::path ground_truth;  // ground_truth.ply
  std::filesystem::path camera;        // camera.json
  // Simulated zero-shot predictions for the training frames (a stand-in for
  // the baseline regressor's out-of-fold predictions).
  std::filesystem::path train_predictions;
};

// Renders the frames, applies the camera effects (CaptureFrame of
// synth/camera_effects.h, keyed by the frame's index over both sequences) and
// writes the dataset, the ground-truth splat and the camera under `folder`.
DemoSceneFiles WriteDemoScene(const std::filesystem::path& folder,
                              const DemoScene& scene,
                              const DemoSceneOptions& options);

// A `posecompass run` config over the written files: the reconstruction of
// the splat from the training frames (random initialisation, 3000
// iterations), the regressor stages on (baseline, zero-shot difficulty from
// its out-of-fold predictions), candidates, scores with all three criteria,
// the none / random / PoseCompass / posecompass-diverse arms at K poses (0:
// N) and the oracle-splat and oracle arms (the ground truth at the test
// poses), renders, alignment, fine-tunes, eval and the report in `work`.
struct RunConfig;
RunConfig DemoRunConfig(const DemoSceneFiles& files, const std::filesystem::path& work, int k);

// The terms of f_gs that ReconstructionCheck correlates with the true error,
// in the order of its table: name, what it is.
struct ObservabilityTermInfo {
  const char* name;
  const char* meaning;
  bool factor;  // a factor of f_gs (else a diagnostic of the view)
};
const std::vector<ObservabilityTermInfo>& ObservabilityTermTable();
// Their values for one candidate, in the table's order.
std::vector<double> ObservabilityTermValues(const ObservabilityTerms& terms);

// One candidate of the check: the true error of its render and f_gs's terms.
struct ReconstructionCheckRow {
  std::string name;           // the candidate's name in scores.csv
  double psnr = 0.0;          // reconstruction's render against the ground truth's, dB (RGB)
  double ssim = 0.0;          // the same pair's SSIM on luminance
  std::vector<double> terms;  // ObservabilityTermValues, [ObservabilityTermTable().size()]
};

struct ReconstructionCheckResult {
  nlohmann::ordered_json json;               // work/reconstruction_check.json
  std::vector<ReconstructionCheckRow> rows;  // the candidates, in scores.csv order
};

// The demo's measured answer to "does observability find the bad views":
// the run's reconstruction (work/reconstruction.ply) against the ground
// truth, rendered at `camera`: the mean PSNR over the test poses, and over
// up to `max_candidates` rows of work/scores.csv (evenly spaced) the Spearman
// correlation between each candidate's f_gs and the PSNR of the
// reconstruction's render against the ground truth's. Beside it, the same
// correlation (with PSNR and with SSIM) of every term of f_gs, recomputed on
// the reconstruction with `observability` (the run's options) by the code
// that scored the run: json["terms"], one entry per ObservabilityTermTable()
// row, and json["terms_match_scores"] says whether the recomputed f_gs equals
// scores.csv's bit for bit; json["variants"] gives the same correlations for
// every ObservabilityVariant (json["variant"] is the one the run scored with). The report shows it
// when written to work/reconstruction_check.json.
ReconstructionCheckResult ReconstructionCheck(const std::filesystem::path& work,
                                              const GaussianScene& ground_truth,
                                              const std::vector<Pose>& test,
                                              const Intrinsics& camera,
                                              const ObservabilityOptions& observability,
                                              size_t max_candidates,
                                              int threads);

// The rows as CSV (work/reconstruction_check.csv): `name,psnr,ssim,` then the
// term names; shortest round-trip numbers.
std::string ReconstructionCheckCsv(const ReconstructionCheckResult& result);

}  // namespace posecompass
