// Pose accuracy of predictions against ground truth (DESIGN §7): median and mean
// translation (cm) and rotation (deg, 2 acos|<q, q'>|) errors and recalls.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "posecompass/geometry/scene_scale.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"

namespace posecompass {

struct RecallThreshold {
  const char* key;        // JSON key, e.g. "5cm_5deg"
  double translation_cm;  // errors must be strictly below both
  double rotation_deg;
};

// The six recalls always reported: 2cm/2deg, 5cm/5deg, 10cm/5deg, 25cm/2deg, 50cm/5deg,
// 500cm/10deg.
const std::vector<RecallThreshold>& RecallThresholds();

struct EvalOptions {
  bool allow_missing_predictions =
      false;  // else a ground-truth frame without a prediction is an error
  // The dataset's units (DESIGN §3): errors are measured in scene units and
  // converted to metres with it (exactly the same numbers for metric data);
  // the recall thresholds are compared at this scale. With an assumed scale
  // the summary reports scene units and fractions of the extent instead.
  SceneScale scale;
};

struct EvalSummary {
  SceneScale scale;    // EvalOptions::scale: how the lengths below were reported
  size_t count = 0;    // matched frames
  size_t missing = 0;  // ground-truth frames without a prediction
  size_t unused = 0;   // predictions whose name is not a ground-truth frame
  // Translation errors in centimetres at `scale` (with an assumed scale, the
  // centimetres it assumes: for the recalls, never reported as cm).
  double median_translation_cm = 0.0;
  double median_rotation_deg = 0.0;
  double mean_translation_cm = 0.0;
  double mean_rotation_deg = 0.0;
  double median_translation_units = 0.0;  // the same in scene units
  double mean_translation_units = 0.0;
  std::vector<double> recall;             // [RecallThresholds().size()], fractions in [0, 1]
  std::vector<std::string> names;         // [count] matched frames, ground-truth order
  std::vector<double> translation_cm;     // [count]
  std::vector<double> translation_units;  // [count] scene units
  std::vector<double> rotation_deg;       // [count]

  // {"count", "median_translation_cm", ..., "recall": {"2cm_2deg": ..}}; with
  // a stated scale also "metres_per_unit". With an assumed scale: {"count",
  // "units": "scene", "metres_per_unit_assumed", "scene_extent_units",
  // "median_translation_units", "median_translation_fraction",
  // "median_rotation_deg", "mean_translation_units",
  // "mean_translation_fraction", "mean_rotation_deg",
  // "recall_at_assumed_scale": {"2cm_2deg": ..}}.
  nlohmann::ordered_json ToJson() const;
  // A few human-readable lines.
  std::string Report() const;
};

// Matches predictions to ground-truth frames by name. Throws InputError for a
// missing prediction (unless allowed), duplicate prediction names, or no match.
EvalSummary EvaluatePredictions(const std::vector<Frame>& ground_truth,
                                const PoseTable& predictions,
                                const EvalOptions& options = {});

}  // namespace posecompass
