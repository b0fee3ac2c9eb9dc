// Scene units (DESIGN §3 "Units"): how many metres one unit of a dataset's
// coordinates is, and how that was known. 7-Scenes, Cambridge, the demo and
// pose CSVs are metric; COLMAP and NeRF poses are in arbitrary units. Every
// metre-valued setting (the pool's dt and box margin, the f_gs offsets, the
// recall thresholds, the coverage distance's metres per radian) is turned into
// scene units once, through SceneScale::ToUnits; every reported length is
// turned back through ToMetres, so a metric dataset's figures are unchanged.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "posecompass/geometry/pose.h"

namespace posecompass {

// How the metres per unit were known.
enum class ScaleSource {
  kMetric,   // the dataset's format is metric: 1 m per unit
  kStated,   // the user gave --metres-per-unit (config metres_per_unit)
  kAssumed,  // neither: the unstated-scale rule below
};
std::string_view ScaleSourceName(ScaleSource source);

// The typical extent (TrajectoryExtent) of a training trajectory in metres, which
// the unstated-scale rule assumes a dataset of arbitrary units has. Measured
// on the shared real datasets with a throwaway script over their training
// splits' camera centres (../shared/data: 7-Scenes heads, 1000 training
// frames: 0.48396 m; Cambridge ShopFacade, 231 training frames: 11.4307 m).
// They are the only scenes of each kind there.
inline constexpr double kIndoorTypicalExtentM = 0.48396;
inline constexpr double kOutdoorTypicalExtentM = 11.4307;

// The extent of a set of camera centres: their RMS distance from their mean,
// sqrt((1/N) sum_i ||t_i - mean(t)||^2) (sqrt(3) sigma_t of DESIGN §5), in
// the poses' units. 0 for fewer than two distinct centres.
double TrajectoryExtent(const std::vector<Pose>& poses);

struct SceneScale {
  double metres_per_unit = 1.0;  // metres per scene unit (> 0)
  ScaleSource source = ScaleSource::kMetric;
  double extent = 0.0;  // TrajectoryExtent of the training centres, scene units

  // Whether lengths are reported in metres: the scale is known (metric or
  // stated). Otherwise they are reported in scene units and as fractions of
  // the extent.
  bool Known() const { return source != ScaleSource::kAssumed; }
  // A metre-valued setting in scene units; exact (x / 1) for metric data.
  double ToUnits(double metres) const { return metres / metres_per_unit; }
  // A scene-unit length in metres; exact (x * 1) for metric data.
  double ToMetres(double units) const { return units * metres_per_unit; }
  // A scene-unit length as a fraction of the extent (NaN when it is 0).
  double Fraction(double units) const;
  // One line for logs: "1 m per unit (metric)", "0.5 m per unit (stated)",
  // "0.157 m per unit (assumed: ...)".
  std::string Describe() const;
  // The warning printed when the scale is assumed: errors are in scene units
  // and --metres-per-unit states the scale. Empty when the scale is known.
  std::string Warning() const;
};

struct SceneScaleOptions {
  // Metres per scene unit as the user states it (--metres-per-unit,
  // metres_per_unit); unset: 1 for a metric dataset, else the rule.
  std::optional<double> metres_per_unit;
  // The unstated-scale rule: a non-metric training trajectory is assumed to
  // have this TrajectoryExtent in metres (kIndoorTypicalExtentM or
  // kOutdoorTypicalExtentM, from the candidate preset), so metres_per_unit =
  // typical_extent_m / TrajectoryExtent(training).
  double typical_extent_m = kIndoorTypicalExtentM;

  // Throws InputError naming --metres-per-unit unless it is unset or a finite
  // number > 0.
  void Check() const;
};

// The scale of a training set whose format is (or is not) metric. A stated
// scale applies to any dataset; an unstated one is 1 for metric data and the
// rule otherwise. Throws InputError for a bad stated value, and for an
// unstated scale of a non-metric set whose extent is 0 (it suggests the flag).
SceneScale MakeSceneScale(const std::vector<Pose>& training,
                          bool metric,
                          const SceneScaleOptions& options);

}  // namespace posecompass
