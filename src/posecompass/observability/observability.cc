#include "posecompass/observability/observability.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <cmath>

#include "posecompass/image/ssim.h"
#include "posecompass/util/error.h"
#include "posecompass/util/progress.h"
#include "posecompass/util/stopwatch.h"

namespace posecompass {

double VariantScore(ObservabilityVariant variant, double ssim, const ObservabilityMeans& means) {
  switch (variant) {
    case ObservabilityVariant::kPaper:
      return ssim * means.weighted;
    case ObservabilityVariant::kNoRatio:
      return ssim * means.weight;
    case ObservabilityVariant::kCoverage:
      return ssim * means.opacity_gate;
  }
  return ssim * means.weighted;
}

void ObservabilityOptions::Check() const {
  PC_CHECK_INPUT(scoring_width >= 16 && scoring_width <= 8192,
                 "--scoring-width must be in [16, 8192] pixels (got {})",
                 scoring_width);
  PC_CHECK_INPUT(
      std::isfinite(offset) && offset > 0, "--gs-offset must be positive (got {})", offset);
  PC_CHECK_INPUT(std::isfinite(offset_deg) && std::abs(offset_deg) < 90,
                 "--gs-offset-deg must be in (-90, 90) (got {})",
                 offset_deg);
  PC_CHECK_INPUT(std::isfinite(gates.opacity) && std::isfinite(gates.luminance) &&
                     std::isfinite(gates.entropy_bits),
                 "gate thresholds must be finite");
  PC_CHECK_INPUT(threads >= 0, "--threads must be >= 0 (got {})", threads);
}

Pose OffsetView(const Pose& world_from_cam, double sign, const ObservabilityOptions& options) {
  Pose cam_from_view;
  cam_from_view.rotation = Eigen::Quaterniond(
      Eigen::AngleAxisd(sign * options.offset_deg * M_PI / 180.0, Eigen::Vector3d::UnitY()));
  cam_from_view.translation = Eigen::Vector3d(sign * options.offset, 0.0, 0.0);
  return world_from_cam * cam_from_view;
}

// Per-thread state: a single-threaded renderer, its three frames and luminances.
struct ObservabilityScorer::Workspace {
  explicit Workspace(const RenderOptions& options) : renderer(options) {}
  Renderer renderer;
  RenderResult frames[3];
  double render_seconds = 0.0;
  double maps_seconds = 0.0;
  std::uint64_t blends = 0;
};

ObservabilityScorer::ObservabilityScorer(const PreparedScene& scene,
                                         const Intrinsics& camera,
                                         const Similarity& splat_from_world,
                                         const ObservabilityOptions& options)
    : scene_(scene),
      camera_(camera.ScaledToWidth(options.scoring_width)),
      splat_from_world_(splat_from_world),
      options_(options) {
  options_.Check();
  camera.Check("camera");
}

ObservabilityScorer::~ObservabilityScorer() = default;

ObservabilityScore ObservabilityScorer::ScoreWith(Workspace& workspace,
                                                  const Pose& world_from_cam,
                                                  ObservabilityViews* views,
                                                  ObservabilityMeans* means) const {
  Stopwatch stopwatch;
  const Pose poses[3] = {world_from_cam,
                         OffsetView(world_from_cam, +1.0, options_),
                         OffsetView(world_from_cam, -1.0, options_)};
  for (int v = 0; v < 3; ++v) {
    workspace.renderer.Render(
        scene_, splat_from_world_.TransformPose(poses[v]), camera_, &workspace.frames[v]);
    workspace.blends += workspace.frames[v].stats.blends;
  }
  workspace.render_seconds += stopwatch.Lap();
  const Image center = Luminance(workspace.frames[0].rgb);
  const Image plus = Luminance(workspace.frames[1].rgb);
  const Image minus = Luminance(workspace.frames[2].rgb);
  const auto ssim = SsimAgainst(center, {&plus, &minus});
  ObservabilityScore score;
  score.ssim = std::max(0.0, std::min(ssim[0], ssim[1]));
  // A variant needs the means; the paper's f_gs does not (and skips pixels).
  const bool paper = options_.variant == ObservabilityVariant::kPaper;
  ObservabilityMeans variant_means;
  if (!paper && means == nullptr) means = &variant_means;
  ObservabilityMaps maps = ComputeObservabilityMaps(
      center, plus, minus, workspace.frames[0].alpha, views != nullptr, options_.gates, means);
  score.weighted_mean = maps.weighted_mean;
  score.f_gs =
      paper ? score.ssim * score.weighted_mean : VariantScore(options_.variant, score.ssim, *means);
  workspace.maps_seconds += stopwatch.Seconds();
  if (views != nullptr) {
    views->center = workspace.frames[0];
    views->plus = workspace.frames[1];
    views->minus = workspace.frames[2];
    views->maps = std::move(maps);
  }
  return score;
}

ObservabilityScore ObservabilityScorer::Score(const Pose& world_from_cam,
                                              ObservabilityViews* views) const {
  RenderOptions render_options;
  render_options.threads = 1;
  Workspace workspace(render_options);
  return ScoreWith(workspace, world_from_cam, views, nullptr);
}

ObservabilityTerms ObservabilityScorer::Terms(const Pose& world_from_cam) const {
  RenderOptions render_options;
  render_options.threads = 1;
  Workspace workspace(render_options);
  ObservabilityTerms terms;
  const ObservabilityScore score = ScoreWith(workspace, world_from_cam, nullptr, &terms.means);
  terms.f_gs = score.f_gs;
  terms.ssim = score.ssim;
  return terms;
}

template <typename ScoreOne>
ObservabilitySummary ObservabilityScorer::ForEachCandidate(size_t count,
                                                           const ScoreOne& score) const {
  const Stopwatch stopwatch;
  RenderOptions render_options;
  render_options.threads = 1;  // parallel across candidates instead
  tbb::enumerable_thread_specific<Workspace> workspaces(render_options);
  ProgressBar progress("observability", static_cast<long long>(count));
  const int threads = options_.threads > 0 ? options_.threads : tbb::info::default_concurrency();
  tbb::task_arena arena(threads);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, count, 1),
                      [&](const tbb::blocked_range<size_t>& range) {
                        Workspace& workspace = workspaces.local();
                        for (size_t i = range.begin(); i != range.end(); ++i) {
                          score(workspace, i);
                          progress.Advance();
                        }
                      });
  });
  progress.Finish();
  ObservabilitySummary summary;
  summary.candidates = count;
  for (const Workspace& workspace : workspaces) {
    summary.render_seconds += workspace.render_seconds;
    summary.maps_seconds += workspace.maps_seconds;
    summary.blends += workspace.blends;
  }
  summary.seconds = stopwatch.Seconds();
  return summary;
}

std::vector<ObservabilityScore> ObservabilityScorer::ScoreAll(const std::vector<Pose>& poses,
                                                              ObservabilitySummary* summary) const {
  std::vector<ObservabilityScore> scores(poses.size());
  const ObservabilitySummary totals =
      ForEachCandidate(poses.size(), [&](Workspace& workspace, size_t i) {
        scores[i] = ScoreWith(workspace, poses[i], nullptr, nullptr);
      });
  if (summary != nullptr) *summary = totals;
  return scores;
}

std::vector<ObservabilityTerms> ObservabilityScorer::TermsAll(
    const std::vector<Pose>& poses) const {
  std::vector<ObservabilityTerms> terms(poses.size());
  ForEachCandidate(poses.size(), [&](Workspace& workspace, size_t i) {
    const ObservabilityScore score = ScoreWith(workspace, poses[i], nullptr, &terms[i].means);
    terms[i].f_gs = score.f_gs;
    terms[i].ssim = score.ssim;
  });
  return terms;
}

}  // namespace posecompass
