#include "posecompass/eval/coverage.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "posecompass/util/error.h"
#include "posecompass/util/statistics.h"

namespace posecompass {
namespace {

using Json = nlohmann::ordered_json;

constexpr double kDegreesPerRadian = 180.0 / M_PI;

Json SpreadJson(const Spread& spread) {
  const auto number = [](double value) { return std::isfinite(value) ? Json(value) : Json(); };
  return {
      {"p10", number(spread.p10)}, {"median", number(spread.median)}, {"p90", number(spread.p90)}};
}

Json FiniteOrNull(double value) { return std::isfinite(value) ? Json(value) : Json(); }

}  // namespace

double CoverageDistance(const Pose& a, const Pose& b) {
  return (a.translation - b.translation).norm() +
         kCoverageMetresPerRadian * GeodesicAngle(a.rotation, b.rotation);
}

std::vector<NearestPose> NearestPoses(const std::vector<Pose>& queries,
                                      const std::vector<Pose>& references,
                                      double units_per_radian) {
  PC_CHECK_INPUT(!references.empty(), "coverage: no reference poses to measure against");
  std::vector<NearestPose> nearest(queries.size());
  for (size_t q = 0; q < queries.size(); ++q) {
    const Pose& query = queries[q];
    NearestPose best;
    best.distance_m = std::numeric_limits<double>::infinity();
    for (size_t r = 0; r < references.size(); ++r) {
      // d_m >= the centre distance, so a reference whose centre alone is no
      // nearer cannot win (ties keep the lower index).
      const double centre = (references[r].translation - query.translation).norm();
      if (!(centre < best.distance_m)) continue;
      const double angle = GeodesicAngle(references[r].rotation, query.rotation);
      const double distance = centre + units_per_radian * angle;
      if (distance < best.distance_m) {
        best = {r, distance, centre, angle * kDegreesPerRadian};
      }
    }
    nearest[q] = best;
  }
  return nearest;
}

double Quantile(std::vector<double> values, double q) {
  if (values.empty()) return std::nan("");
  std::sort(values.begin(), values.end());
  const double position = std::clamp(q, 0.0, 1.0) * static_cast<double>(values.size() - 1);
  const size_t below = static_cast<size_t>(std::floor(position));
  const size_t above = std::min(below + 1, values.size() - 1);
  const double fraction = position - static_cast<double>(below);
  return values[below] + fraction * (values[above] - values[below]);
}

Spread SpreadOf(std::vector<double> values) {
  return {Quantile(values, 0.1), Median(values), Quantile(values, 0.9)};
}

CoverageSummary TestToTrainCoverage(const std::vector<Pose>& test,
                                    const std::vector<Pose>& train,
                                    const SceneScale& scale) {
  PC_CHECK_INPUT(!test.empty(), "coverage: the test split has no poses");
  PC_CHECK_INPUT(!train.empty(), "coverage: the training split has no poses");
  CoverageSummary summary;
  summary.scale = scale;
  summary.frames = NearestPoses(test, train, scale.ToUnits(kCoverageMetresPerRadian));
  for (NearestPose& frame : summary.frames) {
    frame.distance_m = scale.ToMetres(frame.distance_m);
    frame.centre_m = scale.ToMetres(frame.centre_m);
  }
  summary.train_frames = train.size();
  std::vector<double> distance, centre, rotation;
  for (size_t i = 0; i < test.size(); ++i) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const Pose& pose : train) {
      nearest = std::min(nearest, (pose.translation - test[i].translation).norm());
    }
    summary.nearest_centre_m.push_back(scale.ToMetres(nearest));
    distance.push_back(summary.frames[i].distance_m);
    centre.push_back(100.0 * summary.nearest_centre_m.back());
    rotation.push_back(summary.frames[i].rotation_deg);
  }
  summary.distance_m = SpreadOf(distance);
  summary.centre_cm = SpreadOf(centre);
  summary.rotation_deg = SpreadOf(rotation);
  return summary;
}

namespace {

// A spread of metres (centimetres: per_metre 100) at an assumed scale in
// scene units, or as fractions of the scene extent.
Spread InUnits(const Spread& metres, const SceneScale& scale, double per_metre = 1.0) {
  const auto units = [&](double value) { return scale.ToUnits(value / per_metre); };
  return {units(metres.p10), units(metres.median), units(metres.p90)};
}
Spread AsFraction(const Spread& units, const SceneScale& scale) {
  return {scale.Fraction(units.p10), scale.Fraction(units.median), scale.Fraction(units.p90)};
}

}  // namespace

Json CoverageSummary::ToJson() const {
  if (!scale.Known()) {
    const Spread d = InUnits(distance_m, scale);
    const Spread centre = InUnits(centre_cm, scale, 100.0);
    return {{"test_frames", frames.size()},
            {"train_frames", train_frames},
            {"units", "scene"},
            {"units_per_radian", scale.ToUnits(kCoverageMetresPerRadian)},
            {"scene_extent_units", scale.extent},
            {"d_units", SpreadJson(d)},
            {"d_fraction", SpreadJson(AsFraction(d, scale))},
            {"centre_units", SpreadJson(centre)},
            {"centre_fraction", SpreadJson(AsFraction(centre, scale))},
            {"rotation_deg", SpreadJson(rotation_deg)}};
  }
  return {{"test_frames", frames.size()},
          {"train_frames", train_frames},
          {"metres_per_radian", kCoverageMetresPerRadian},
          {"d_m", SpreadJson(distance_m)},
          {"centre_cm", SpreadJson(centre_cm)},
          {"rotation_deg", SpreadJson(rotation_deg)}};
}

std::string CoverageSummary::Report() const {
  if (!scale.Known()) {
    const Spread d = InUnits(distance_m, scale);
    return fmt::format(
        "test-to-train coverage ({} test against {} training poses): median d_m {:.4g} units "
        "({:.3f} of the scene extent; {:.4g} units to the nearest centre, {:.1f} deg); p10 "
        "{:.4g}, p90 {:.4g} units",
        frames.size(),
        train_frames,
        d.median,
        scale.Fraction(d.median),
        InUnits(centre_cm, scale, 100.0).median,
        rotation_deg.median,
        d.p10,
        d.p90);
  }
  return fmt::format(
      "test-to-train coverage ({} test against {} training poses): median d_m {:.3f} ({:.1f} cm, "
      "{:.1f} deg); p10 {:.3f}, p90 {:.3f}",
      frames.size(),
      train_frames,
      distance_m.median,
      centre_cm.median,
      rotation_deg.median,
      distance_m.p10,
      distance_m.p90);
}

const std::vector<double>& CoverageBinEdges() {
  static const std::vector<double> edges = {
      0.0, 0.1, 0.2, 0.3, 0.5, std::numeric_limits<double>::infinity()};
  return edges;
}

std::vector<ErrorBin> BinErrorsByDistance(const std::vector<double>& distance_m,
                                          const std::vector<double>& translation_cm,
                                          const std::vector<double>& rotation_deg,
                                          const std::vector<double>& edges) {
  PC_CHECK_INPUT(
      distance_m.size() == translation_cm.size() && distance_m.size() == rotation_deg.size(),
      "error bins: {} distances, {} translation and {} rotation errors",
      distance_m.size(),
      translation_cm.size(),
      rotation_deg.size());
  PC_CHECK_INPUT(edges.size() >= 2 && std::is_sorted(edges.begin(), edges.end()),
                 "error bins: need at least two ascending edges");
  const size_t bins = edges.size() - 1;
  std::vector<std::vector<double>> translation(bins), rotation(bins);
  for (size_t i = 0; i < distance_m.size(); ++i) {
    PC_CHECK_INPUT(!std::isnan(distance_m[i]), "error bins: frame {} has no distance", i);
    // The bin whose [low, high) holds the distance; below the first edge: bin 0;
    // at or above the last edge: the last bin.
    const auto above = std::upper_bound(edges.begin() + 1, edges.end() - 1, distance_m[i]);
    const size_t bin = static_cast<size_t>(above - (edges.begin() + 1));
    translation[bin].push_back(translation_cm[i]);
    rotation[bin].push_back(rotation_deg[i]);
  }
  std::vector<ErrorBin> result(bins);
  for (size_t b = 0; b < bins; ++b) {
    result[b].low_m = edges[b];
    result[b].high_m = edges[b + 1];
    result[b].count = translation[b].size();
    result[b].median_translation_cm = Median(translation[b]);
    result[b].median_rotation_deg = Median(rotation[b]);
  }
  return result;
}

Json ErrorBinsJson(const std::vector<ErrorBin>& bins, const SceneScale& scale) {
  Json json = Json::array();
  for (const ErrorBin& bin : bins) {
    if (!scale.Known()) {
      const double translation = scale.ToUnits(bin.median_translation_cm / 100.0);
      json.push_back({{"low_units", scale.ToUnits(bin.low_m)},
                      {"high_units", FiniteOrNull(scale.ToUnits(bin.high_m))},
                      {"count", bin.count},
                      {"median_translation_units", FiniteOrNull(translation)},
                      {"median_translation_fraction", FiniteOrNull(scale.Fraction(translation))},
                      {"median_rotation_deg", FiniteOrNull(bin.median_rotation_deg)}});
      continue;
    }
    json.push_back({{"low_m", bin.low_m},
                    {"high_m", FiniteOrNull(bin.high_m)},
                    {"count", bin.count},
                    {"median_translation_cm", FiniteOrNull(bin.median_translation_cm)},
                    {"median_rotation_deg", FiniteOrNull(bin.median_rotation_deg)}});
  }
  return json;
}

std::string ErrorBinsReport(const std::vector<ErrorBin>& bins, const SceneScale& scale) {
  std::string text;
  for (const ErrorBin& bin : bins) {
    if (!scale.Known()) {
      const double low = scale.ToUnits(bin.low_m), high = scale.ToUnits(bin.high_m);
      const std::string range = std::isfinite(high) ? fmt::format("[{:.3g}, {:.3g})", low, high)
                                                    : fmt::format(">= {:.3g}", low);
      if (!text.empty()) text += "\n";
      text += bin.count == 0
                  ? fmt::format("  d_m {:<14}: no frames", range)
                  : fmt::format("  d_m {:<14}: {:>4} frames, median {:.4g} units, {:.3f} deg",
                                range,
                                bin.count,
                                scale.ToUnits(bin.median_translation_cm / 100.0),
                                bin.median_rotation_deg);
      continue;
    }
    const std::string range = std::isfinite(bin.high_m)
                                  ? fmt::format("[{:.2f}, {:.2f})", bin.low_m, bin.high_m)
                                  : fmt::format(">= {:.2f}", bin.low_m);
    if (!text.empty()) text += "\n";
    text += bin.count == 0 ? fmt::format("  d_m {:<12}: no frames", range)
                           : fmt::format("  d_m {:<12}: {:>4} frames, median {:.2f} cm, {:.3f} deg",
                                         range,
                                         bin.count,
                                         bin.median_translation_cm,
                                         bin.median_rotation_deg);
  }
  return text;
}

}  // namespace posecompass
