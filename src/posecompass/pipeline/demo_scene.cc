#include "posecompass/pipeline/demo_scene.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "posecompass/image/image_io.h"
#include "posecompass/image/image_maps.h"
#include "posecompass/image/ssim.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/io/seven_scenes_writer.h"
#include "posecompass/pipeline/run_config.h"
#include "posecompass/ranking/score_table.h"
#include "posecompass/reconstruct/trainer.h"
#include "posecompass/render/renderer.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/synth/gaussian_patches.h"
#include "posecompass/synth/rooms.h"
#include "posecompass/synth/trajectory.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/numbers.h"
#include "posecompass/util/random.h"
#include "posecompass/util/statistics.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using Eigen::Vector3d;
using Eigen::Vector3f;

// The training path's trajectory settings: `frames` poses within about 1.2 m
// of the middle of the room at 1.4 +- 0.2 m; the test walks below start from it.
TrajectoryOptions RoomTrajectory(int frames, uint64_t seed) {
  TrajectoryOptions trajectory;
  trajectory.frames = static_cast<size_t>(frames);
  trajectory.extent = 1.2;
  trajectory.height = 1.4;
  trajectory.height_range = 0.2;
  trajectory.seed = seed;
  return trajectory;
}

std::vector<Pose> TrainingPath(const DemoSceneOptions& options) {
  return GenerateHandheldTrajectory(RoomTrajectory(options.train_frames, options.seed));
}

// The old split (TestWalk::kNear): the same curve sampled at other points,
// moved sideways by test_offset on a slow circle and turned 4 degrees about
// the vertical: near, never on, the path. Its coverage is far closer than
// 7-Scenes': median d_m 0.116 (6.5 cm, 4.0 deg) on seed 0, 0.116-0.129 over
// seeds 0-4 at 240 / 60 frames.
std::vector<Pose> NearTestPath(const DemoSceneOptions& options) {
  std::vector<Pose> poses =
      GenerateHandheldTrajectory(RoomTrajectory(options.test_frames, options.seed));
  const Eigen::Quaterniond turn(
      Eigen::AngleAxisd(4.0 * std::numbers::pi / 180.0, Vector3d::UnitZ()));
  for (size_t i = 0; i < poses.size(); ++i) {
    const double phase =
        6.0 * std::numbers::pi * static_cast<double>(i) / static_cast<double>(poses.size());
    poses[i].translation += options.test_offset * Vector3d(std::cos(phase), std::sin(phase), 0.0);
    poses[i].rotation = (turn * poses[i].rotation).normalized();
  }
  return poses;
}

// The test split's own hand-held walk (TestWalk::kWalk), as 7-Scenes' test
// sequences are separately recorded: the same generator with its own seed
// (so its own wobbles, phase and sweeps), one and a half loops instead of
// two, a wider look-around and pitch. It keeps the training path's room
// (centres within about 1.2 m of the middle of the 6 m room, 1.25-1.55 m
// high, above every object; pitch -35..+15 deg, so each frame sees the room
// from 1.8 m or more: demo_scene_test checks it by ray casting).
//
// Its parameters were chosen by the split's test-to-train coverage alone
// (eval/coverage.h; never by a pose error), aiming at 7-Scenes' range
// (DESIGN §5): median d_m in [0.20, 0.30] and median rotation to the nearest
// training pose >= 12 deg. Over seeds 0-4 it gives, at 240 / 60 frames,
// median d_m 0.281 0.240 0.280 0.274 0.250 (nearest centre 13.6 10.7 12.9
// 11.1 12.0 cm, rotation 15.9 15.9 17.4 19.5 12.8 deg), and at --quick's
// 120 / 30 0.251 0.246 0.287 0.284 0.264 (14.7 12.1 13.4 11.0 11.9 cm, 15.5
// 16.7 17.5 17.9 13.9 deg). 7-Scenes: 0.20-0.33, 9.7-18.4 cm, 14.9-19.1 deg.
std::vector<Pose> WalkTestPath(const DemoSceneOptions& options) {
  TrajectoryOptions trajectory =
      RoomTrajectory(options.test_frames, MixBits(options.seed ^ 0x77616c6bULL));  // "walk"
  trajectory.height_range = 0.15;
  trajectory.loops = 1.5;
  trajectory.look_around_deg = 80;
  trajectory.pitch_deg = 25;
  trajectory.roll_deg = 8;
  return GenerateHandheldTrajectory(trajectory);
}

std::vector<Pose> TestPath(const DemoSceneOptions& options) {
  switch (options.test_walk) {
    case TestWalk::kWalk:
      return WalkTestPath(options);
    case TestWalk::kNear:
      return NearTestPath(options);
  }
  FailInternal(__FILE__, __LINE__, "unknown test walk {}", static_cast<int>(options.test_walk));
}

}  // namespace

TestWalk ParseTestWalk(const std::string& name, const std::string& field) {
  if (name == "walk") return TestWalk::kWalk;
  if (name == "near") return TestWalk::kNear;
  ThrowInputError("{}: '{}' is not a test walk (walk or near)", field, name);
}

const char* TestWalkName(TestWalk walk) { return walk == TestWalk::kWalk ? "walk" : "near"; }

void DemoSceneOptions::Check() const {
  PC_CHECK_INPUT(train_frames >= 2 && test_frames >= 1,
                 "demo scene: need >= 2 training and >= 1 test frames");
  PC_CHECK_INPUT(width >= 8 && height >= 8, "demo scene: frames of at least 8x8 pixels");
  PC_CHECK_INPUT(
      spacing >= 0.01 && spacing <= 0.5, "demo scene: spacing in [0.01, 0.5] m, not {}", spacing);
  effects.Check();
}

DemoScene BuildDemoScene(const DemoSceneOptions& options) {
  options.Check();
  DemoScene demo;
  demo.camera.fx = demo.camera.fy = 0.8 * options.width;
  demo.camera.cx = 0.5 * options.width;
  demo.camera.cy = 0.5 * options.height;
  demo.camera.width = options.width;
  demo.camera.height = options.height;
  const SyntheticScene room = DemoRoom(options.seed);
  SplatOptions splat;
  splat.spacing = options.spacing;
  demo.ground_truth = MakeGaussians(room, splat);
  DemoPaths paths = BuildDemoPaths(options);
  demo.train = std::move(paths.train);
  demo.test = std::move(paths.test);
  return demo;
}

DemoPaths BuildDemoPaths(const DemoSceneOptions& options) {
  options.Check();
  return {TrainingPath(options), TestPath(options)};
}

DemoSceneFiles WriteDemoScene(const fs::path& folder,
                              const DemoScene& scene,
                              const DemoSceneOptions& options) {
  DemoSceneFiles files;
  files.dataset = folder / "dataset";
  files.ground_truth = folder / "ground_truth.ply";
  files.camera = folder / "camera.json";
  files.train_predictions = folder / "train_predictions.csv";
  CreateDirectories(folder);
  WritePly(files.ground_truth, scene.ground_truth);
  WriteCameraJson(files.camera, scene.camera);
  const PreparedScene prepared(scene.ground_truth);
  Renderer renderer;
  const std::vector<SevenScenesSequence> sequences = {{Split::kTrain, scene.train},
                                                      {Split::kTest, scene.test}};
  const std::vector<PoseTable> tables = WriteSevenScenesFolder(
      files.dataset, sequences, [&](size_t sequence, size_t frame, const fs::path& path) {
        const RenderResult render =
            renderer.Render(prepared, sequences[sequence].poses[frame], scene.camera);
        const uint64_t frame_key = (sequence == 0 ? 0 : scene.train.size()) + frame;
        WritePng(path, CaptureFrame(render.rgb, options.effects, options.seed, frame_key));
      });
  const std::vector<Pose> predicted =
      SimulatePredictions(scene.train, 0.03, 0.4, 8.0, options.seed + 13);
  PoseTable predictions;
  for (size_t i = 0; i < predicted.size(); ++i) predictions.Add(tables[0].names[i], predicted[i]);
  WritePoseTable(files.train_predictions, predictions);
  return files;
}

RunConfig DemoRunConfig(const DemoSceneFiles& files, const fs::path& work, int k) {
  RunConfig config;
  config.work = work;
  config.train = files.dataset;
  config.camera = files.camera;
  config.reconstruct.enabled = true;
  config.reconstruct.init_options.mode = InitMode::kRandom;
  config.reconstruct.options.iterations = 3000;
  config.select.k = k;
  config.select.strategies = {
      Strategy::kNone, Strategy::kRandom, Strategy::kPoseCompass, Strategy::kPoseCompassDiverse};
  config.model.enabled = true;  // baseline, zero-shot difficulty, fine-tunes, predictions
  // The headroom of the comparison (diagnostics that look at the test poses):
  // oracle-splat on the reconstruction's renders at the test poses, aligned
  // like every strategy, and oracle on the ground truth's, unaligned.
  config.oracle.enabled = true;
  config.oracle.ground_truth = files.ground_truth;
  return config;
}

const std::vector<ObservabilityTermInfo>& ObservabilityTermTable() {
  static const std::vector<ObservabilityTermInfo> table = {
      {"f_gs", "s * mean(w g_hat r)", true},
      {"s", "min(SSIM(I+, I0), SSIM(I-, I0)), at least 0", true},
      {"mean_w_g_hat_r", "mean(w g_hat r)", true},
      {"mean_w", "mean w = mean(sig(a - 0.5) sig(b - 0.2) sig(h - 3))", true},
      {"mean_sig_a", "mean opacity gate sig(a - 0.5)", true},
      {"mean_sig_b", "mean luminance gate sig(b - 0.2)", true},
      {"mean_sig_h", "mean entropy gate sig(h - 3)", true},
      {"mean_g_hat", "mean g_hat (1 unless I0 is flat)", true},
      {"mean_r", "mean r = |I+ - I-| / (|I+| + |I-|)", true},
      {"mean_g_hat_r", "mean(g_hat r)", true},
      {"mean_grad", "mean |grad I0| before normalising (texture)", false},
      {"mean_a", "mean accumulated opacity a of I0", false},
      {"mean_b", "mean luminance b of I0", false},
      {"mean_h", "mean local entropy h of I0, bits", false},
  };
  return table;
}

std::vector<double> ObservabilityTermValues(const ObservabilityTerms& terms) {
  const ObservabilityMeans& m = terms.means;
  return {terms.f_gs,
          terms.ssim,
          m.weighted,
          m.weight,
          m.opacity_gate,
          m.luminance_gate,
          m.entropy_gate,
          m.gradient,
          m.ratio,
          m.gradient_ratio,
          m.raw_gradient,
          m.opacity,
          m.luminance,
          m.entropy_bits};
}

namespace {

double SpearmanOrZero(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() < 2) return 0.0;
  const double rho = SpearmanCorrelation(a, b);
  return std::isfinite(rho) ? rho : 0.0;  // a constant term has no rank order
}

// One entry per term: its median and its rank correlation with each true measure.
nlohmann::ordered_json TermCorrelations(const std::vector<ReconstructionCheckRow>& rows) {
  std::vector<double> psnr, ssim;
  for (const ReconstructionCheckRow& row : rows) {
    psnr.push_back(row.psnr);
    ssim.push_back(row.ssim);
  }
  nlohmann::ordered_json table = nlohmann::ordered_json::array();
  const auto& terms = ObservabilityTermTable();
  for (size_t t = 0; t < terms.size(); ++t) {
    std::vector<double> values;
    for (const ReconstructionCheckRow& row : rows) values.push_back(row.terms[t]);
    table.push_back({{"term", terms[t].name},
                     {"meaning", terms[t].meaning},
                     {"factor", terms[t].factor},
                     {"median", values.empty() ? 0.0 : Median(values)},
                     {"spearman_psnr", SpearmanOrZero(values, psnr)},
                     {"spearman_ssim", SpearmanOrZero(values, ssim)}});
  }
  return table;
}

}  // namespace

ReconstructionCheckResult ReconstructionCheck(const fs::path& work,
                                              const GaussianScene& ground_truth,
                                              const std::vector<Pose>& test,
                                              const Intrinsics& camera,
                                              const ObservabilityOptions& observability,
                                              size_t max_candidates,
                                              int threads) {
  const PreparedScene truth(ground_truth);
  const PreparedScene reconstruction(ReadScene(work / kReconstructionFile));
  RenderOptions options;
  options.threads = threads;
  Renderer renderer(options);
  struct TrueError {
    double psnr;
    double ssim;
  };
  const auto error_at = [&](const Pose& pose) {
    RenderResult a = renderer.Render(truth, pose, camera);
    RenderResult b = renderer.Render(reconstruction, pose, camera);
    for (float& v : a.rgb.data) v = std::clamp(v, 0.0f, 1.0f);
    return TrueError{Psnr(b.rgb, a.rgb), Ssim(Luminance(b.rgb), Luminance(a.rgb))};
  };
  double test_psnr = 0.0;
  for (const Pose& pose : test) test_psnr += error_at(pose).psnr;
  const ScoreTable scores = ReadScoreTable(work / "scores.csv");
  const auto& f_gs = scores.raw[kObservability];
  std::vector<double> gs;
  std::vector<Pose> poses;
  ReconstructionCheckResult result;
  const size_t n = scores.size();
  const size_t count = std::min(n, max_candidates);
  for (size_t j = 0; j < count && !f_gs.empty(); ++j) {
    const size_t row = j * n / count;
    if (!f_gs[row]) continue;
    gs.push_back(*f_gs[row]);
    poses.push_back(scores.poses[row]);
    const TrueError error = error_at(scores.poses[row]);
    result.rows.push_back({scores.names[row], error.psnr, error.ssim, {}});
  }
  // The terms, by the code that scored the run, on the splat it scored with.
  ObservabilityOptions gs_options = observability;
  gs_options.threads = threads;
  const ObservabilityScorer scorer(reconstruction, camera, Similarity{}, gs_options);
  const std::vector<ObservabilityTerms> terms = scorer.TermsAll(poses);
  bool match = true;
  std::vector<double> psnr, ssim;
  for (size_t i = 0; i < terms.size(); ++i) {
    result.rows[i].terms = ObservabilityTermValues(terms[i]);
    match = match && terms[i].f_gs == gs[i];
    psnr.push_back(result.rows[i].psnr);
    ssim.push_back(result.rows[i].ssim);
  }
  // Every variant of f_gs from the same terms (the one formula: VariantScore).
  nlohmann::ordered_json variants = nlohmann::ordered_json::array();
  for (const std::string& name : ObservabilityVariantNames()) {
    const ObservabilityVariant variant = ParseObservabilityVariant(name);
    std::vector<double> values;
    for (const ObservabilityTerms& t : terms)
      values.push_back(VariantScore(variant, t.ssim, t.means));
    variants.push_back({{"variant", name},
                        {"spearman_psnr", SpearmanOrZero(values, psnr)},
                        {"spearman_ssim", SpearmanOrZero(values, ssim)}});
  }
  result.json = {{"width", camera.width},
                 {"height", camera.height},
                 {"test_frames", test.size()},
                 {"test_psnr_vs_ground_truth",
                  test.empty() ? 0.0 : test_psnr / static_cast<double>(test.size())},
                 {"candidates", gs.size()},
                 {"candidate_psnr_median", psnr.empty() ? 0.0 : Median(psnr)},
                 {"spearman_f_gs_psnr", gs.size() >= 2 ? SpearmanCorrelation(gs, psnr) : 0.0},
                 {"candidate_ssim_median", ssim.empty() ? 0.0 : Median(ssim)},
                 {"spearman_f_gs_ssim", gs.size() >= 2 ? SpearmanCorrelation(gs, ssim) : 0.0},
                 {"terms_match_scores", match},
                 {"variant", ObservabilityVariantName(observability.variant)},
                 {"terms", TermCorrelations(result.rows)},
                 {"variants", variants}};
  return result;
}

std::string ReconstructionCheckCsv(const ReconstructionCheckResult& result) {
  std::string csv = "name,psnr,ssim";
  for (const ObservabilityTermInfo& term : ObservabilityTermTable()) {
    csv += ',';
    csv += term.name;
  }
  csv += '\n';
  for (const ReconstructionCheckRow& row : result.rows) {
    csv += row.name;
    for (double value : {row.psnr, row.ssim}) csv += ',' + FormatDouble(value);
    for (double value : row.terms) csv += ',' + FormatDouble(value);
    csv += '\n';
  }
  return csv;
}

}  // namespace posecompass
