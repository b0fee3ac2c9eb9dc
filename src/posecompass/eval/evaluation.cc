#include "posecompass/eval/evaluation.h"

#include <fmt/format.h>

#include <numeric>
#include <unordered_map>

#include "posecompass/util/error.h"
#include "posecompass/util/statistics.h"

namespace posecompass {

const std::vector<RecallThreshold>& RecallThresholds() {
  static const std::vector<RecallThreshold> thresholds = {
      {"2cm_2deg", 2, 2},
      {"5cm_5deg", 5, 5},
      {"10cm_5deg", 10, 5},
      {"25cm_2deg", 25, 2},
      {"50cm_5deg", 50, 5},
      {"500cm_10deg", 500, 10},
  };
  return thresholds;
}

EvalSummary EvaluatePredictions(const std::vector<Frame>& ground_truth,
                                const PoseTable& predictions,
                                const EvalOptions& options) {
  std::unordered_map<std::string, size_t> by_name;
  for (size_t i = 0; i < predictions.size(); ++i) {
    PC_CHECK_INPUT(by_name.emplace(predictions.names[i], i).second,
                   "predictions: frame '{}' appears twice (rows {} and {})",
                   predictions.names[i],
                   by_name[predictions.names[i]] + 2,
                   i + 2);
  }
  EvalSummary summary;
  summary.scale = options.scale;
  std::string first_missing;
  for (const Frame& frame : ground_truth) {
    const auto found = by_name.find(frame.name);
    if (found == by_name.end()) {
      if (summary.missing++ == 0) first_missing = frame.name;
      continue;
    }
    const Pose& predicted = predictions.poses[found->second];
    summary.names.push_back(frame.name);
    const double error = (predicted.translation - frame.world_from_cam.translation).norm();
    summary.translation_units.push_back(error);
    summary.translation_cm.push_back(100.0 * options.scale.ToMetres(error));
    summary.rotation_deg.push_back(
        GeodesicAngle(predicted.rotation, frame.world_from_cam.rotation) * 180.0 / M_PI);
  }
  PC_CHECK_INPUT(summary.missing == 0 || options.allow_missing_predictions,
                 "predictions: no prediction for ground-truth frame '{}' ({} of {} missing; pass "
                 "--allow-missing-predictions to evaluate the matched ones)",
                 first_missing,
                 summary.missing,
                 ground_truth.size());
  summary.count = summary.names.size();
  PC_CHECK_INPUT(summary.count > 0,
                 "predictions: no frame name matches the ground truth (e.g. '{}')",
                 ground_truth.empty() ? "" : ground_truth.front().name);
  summary.unused = predictions.size() - summary.count;
  const double n = static_cast<double>(summary.count);
  summary.median_translation_cm = Median(summary.translation_cm);
  summary.median_rotation_deg = Median(summary.rotation_deg);
  summary.mean_translation_cm =
      std::accumulate(summary.translation_cm.begin(), summary.translation_cm.end(), 0.0) / n;
  summary.mean_rotation_deg =
      std::accumulate(summary.rotation_deg.begin(), summary.rotation_deg.end(), 0.0) / n;
  summary.median_translation_units = Median(summary.translation_units);
  summary.mean_translation_units =
      std::accumulate(summary.translation_units.begin(), summary.translation_units.end(), 0.0) / n;
  for (const RecallThreshold& threshold : RecallThresholds()) {
    size_t hits = 0;
    for (size_t i = 0; i < summary.count; ++i) {
      if (summary.translation_cm[i] < threshold.translation_cm &&
          summary.rotation_deg[i] < threshold.rotation_deg) {
        ++hits;
      }
    }
    summary.recall.push_back(static_cast<double>(hits) / n);
  }
  return summary;
}

nlohmann::ordered_json EvalSummary::ToJson() const {
  nlohmann::ordered_json json;
  json["count"] = count;
  if (!scale.Known()) {
    // Scene units: every length field says so (never a cm field holding units).
    json["units"] = "scene";
    json["metres_per_unit_assumed"] = scale.metres_per_unit;
    json["scene_extent_units"] = scale.extent;
    json["median_translation_units"] = median_translation_units;
    json["median_translation_fraction"] = scale.Fraction(median_translation_units);
    json["median_rotation_deg"] = median_rotation_deg;
    json["mean_translation_units"] = mean_translation_units;
    json["mean_translation_fraction"] = scale.Fraction(mean_translation_units);
    json["mean_rotation_deg"] = mean_rotation_deg;
    nlohmann::ordered_json recalls;
    for (size_t i = 0; i < RecallThresholds().size(); ++i)
      recalls[RecallThresholds()[i].key] = recall[i];
    json["recall_at_assumed_scale"] = recalls;
    if (missing > 0) json["missing"] = missing;
    return json;
  }
  json["median_translation_cm"] = median_translation_cm;
  json["median_rotation_deg"] = median_rotation_deg;
  json["mean_translation_cm"] = mean_translation_cm;
  json["mean_rotation_deg"] = mean_rotation_deg;
  nlohmann::ordered_json recalls;
  for (size_t i = 0; i < RecallThresholds().size(); ++i)
    recalls[RecallThresholds()[i].key] = recall[i];
  json["recall"] = recalls;
  if (missing > 0) json["missing"] = missing;
  if (scale.source == ScaleSource::kStated) json["metres_per_unit"] = scale.metres_per_unit;
  return json;
}

std::string EvalSummary::Report() const {
  if (!scale.Known()) {
    std::string text = fmt::format(
        "frames: {} matched{}\nmedian error: {:.4g} units ({:.2f}% of the scene extent), {:.3f} "
        "deg\nmean error:   {:.4g} units ({:.2f}% of the scene extent), {:.3f} deg\nrecall at the "
        "assumed {:.4g} m per unit:",
        count,
        missing > 0 ? fmt::format(", {} without prediction", missing) : "",
        median_translation_units,
        100.0 * scale.Fraction(median_translation_units),
        median_rotation_deg,
        mean_translation_units,
        100.0 * scale.Fraction(mean_translation_units),
        mean_rotation_deg,
        scale.metres_per_unit);
    for (size_t i = 0; i < recall.size(); ++i) {
      text += fmt::format(" {} {:.1f}%", RecallThresholds()[i].key, 100.0 * recall[i]);
    }
    return text;
  }
  std::string text = fmt::format(
      "frames: {} matched{}\nmedian error: {:.2f} cm, {:.3f} deg\nmean error:   {:.2f} cm, {:.3f} "
      "deg\nrecall:",
      count,
      missing > 0 ? fmt::format(", {} without prediction", missing) : "",
      median_translation_cm,
      median_rotation_deg,
      mean_translation_cm,
      mean_rotation_deg);
  for (size_t i = 0; i < recall.size(); ++i) {
    text += fmt::format(" {} {:.1f}%", RecallThresholds()[i].key, 100.0 * recall[i]);
  }
  return text;
}

}  // namespace posecompass
