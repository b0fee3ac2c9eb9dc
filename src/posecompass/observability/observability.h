// Rendering observability f_gs of DESIGN §5: how trustworthy a candidate's
// render is. Three views are rendered at the scoring resolution (the central
// I0 and I+/I- offset along camera x and turned about camera y); the score is
// s * mean_x(w(x) g_hat(x) r(x)) with s the worse SSIM of I+/I- against I0.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/geometry/similarity.h"
#include "posecompass/image/image_maps.h"
#include "posecompass/render/prepared_scene.h"
#include "posecompass/render/renderer.h"

namespace posecompass {

// Which score the f_gs column holds. `paper` is DESIGN §5's f_gs; the others
// are diagnostics-driven alternatives (docs: the per-term check of the demo),
// never the default.
enum class ObservabilityVariant {
  kPaper,     // s * mean(w g_hat r)
  kNoRatio,   // s * mean(w): without g_hat r (the parallax and edge terms)
  kCoverage,  // s * mean(sig(a - 0.5)): stability times the opacity gate alone
};
std::string_view ObservabilityVariantName(ObservabilityVariant variant);
// Throws InputError naming `where` for an unknown name.
ObservabilityVariant ParseObservabilityVariant(std::string_view name, std::string_view where = {});
std::vector<std::string> ObservabilityVariantNames();

struct ObservabilityOptions {
  int scoring_width = 160;  // renders are the camera scaled to this width, pixels
  // I+/I- move by +/- this along camera x, dataset units: the callers convert
  // the 2 cm default with the dataset's SceneScale (metres / metres_per_unit).
  double offset = 0.02;
  double offset_deg = 2.0;  // and turn by +/- this about camera y, degrees (+ with +)
  GateThresholds gates;     // thresholds of the opacity, luminance and entropy gates
  int threads = 0;          // worker threads; 0 uses every core
  ObservabilityVariant variant = ObservabilityVariant::kPaper;  // what f_gs holds

  void Check() const;
};

// The three views and the maps of one candidate (for --dump-views).
struct ObservabilityViews {
  RenderResult center;  // I0
  RenderResult plus;    // I+
  RenderResult minus;   // I-
  ObservabilityMaps maps;
};

struct ObservabilityScore {
  double f_gs = 0.0;           // s * weighted_mean (or the options' variant)
  double ssim = 0.0;           // s = max(0, min(SSIM(I+, I0), SSIM(I-, I0)))
  double weighted_mean = 0.0;  // mean_x(w g_hat r)
};

// Every term of f_gs for one candidate, beside f_gs itself, from the same three
// renders and the same per-pixel values (a diagnosis of what drives f_gs).
// f_gs and ssim are bit for bit those of ObservabilityScore; means.weighted is
// its weighted_mean.
struct ObservabilityTerms {
  double f_gs = 0.0;         // s * mean(w g_hat r) (or the options' variant)
  double ssim = 0.0;         // s
  ObservabilityMeans means;  // mean of each factor and product over the pixels
};

// The score of `variant` from s and the means of one candidate (kPaper:
// ssim * means.weighted, the bits of ObservabilityScore::f_gs).
double VariantScore(ObservabilityVariant variant, double ssim, const ObservabilityMeans& means);

struct ObservabilitySummary {
  size_t candidates = 0;
  double seconds = 0.0;         // wall time of ScoreAll
  double render_seconds = 0.0;  // summed over threads
  double maps_seconds = 0.0;    // SSIM and maps, summed over threads
  std::uint64_t blends = 0;
};

// The view I+ (sign +1) or I- (sign -1) of world_from_cam:
// world_from_cam * [Ry(sign * offset_deg) | (sign * offset, 0, 0)].
Pose OffsetView(const Pose& world_from_cam, double sign, const ObservabilityOptions& options);

class ObservabilityScorer {
 public:
  // `camera` is the dataset camera (scaled to the scoring width here);
  // `splat_from_world` maps dataset poses into the splat's frame.
  ObservabilityScorer(const PreparedScene& scene,
                      const Intrinsics& camera,
                      const Similarity& splat_from_world,
                      const ObservabilityOptions& options);
  ~ObservabilityScorer();

  const Intrinsics& scoring_camera() const { return camera_; }

  // One candidate on the calling thread; fills `views` when given.
  ObservabilityScore Score(const Pose& world_from_cam, ObservabilityViews* views = nullptr) const;

  // Every candidate in parallel (one candidate per task, each on one thread, so
  // the scores are the same for any thread count). Shows a progress bar on a terminal.
  std::vector<ObservabilityScore> ScoreAll(const std::vector<Pose>& poses,
                                           ObservabilitySummary* summary = nullptr) const;

  // The per-term breakdown of one candidate (Score() with every mean kept).
  ObservabilityTerms Terms(const Pose& world_from_cam) const;
  // The breakdown of every candidate, in parallel as ScoreAll().
  std::vector<ObservabilityTerms> TermsAll(const std::vector<Pose>& poses) const;

 private:
  struct Workspace;
  // The one computation of f_gs: Score(), ScoreAll(), Terms() and TermsAll()
  // all call it; `views` and `means` are filled when given.
  ObservabilityScore ScoreWith(Workspace& workspace,
                               const Pose& world_from_cam,
                               ObservabilityViews* views,
                               ObservabilityMeans* means) const;
  // Calls score(workspace, i) for every i < count, in parallel, with a
  // per-thread workspace; returns the workspaces' summary.
  template <typename ScoreOne>
  ObservabilitySummary ForEachCandidate(size_t count, const ScoreOne& score) const;

  const PreparedScene& scene_;
  Intrinsics camera_;
  Similarity splat_from_world_;
  ObservabilityOptions options_;
};

}  // namespace posecompass
