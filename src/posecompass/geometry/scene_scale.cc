#include "posecompass/geometry/scene_scale.h"

#include <fmt/format.h>

#include <cmath>

#include "posecompass/util/error.h"

namespace posecompass {

std::string_view ScaleSourceName(ScaleSource source) {
  switch (source) {
    case ScaleSource::kMetric:
      return "metric";
    case ScaleSource::kStated:
      return "stated";
    case ScaleSource::kAssumed:
      return "assumed";
  }
  return "unknown";
}

double TrajectoryExtent(const std::vector<Pose>& poses) {
  if (poses.empty()) return 0.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Pose& pose : poses) mean += pose.translation;
  mean /= static_cast<double>(poses.size());
  double sum = 0.0;
  for (const Pose& pose : poses) sum += (pose.translation - mean).squaredNorm();
  return std::sqrt(sum / static_cast<double>(poses.size()));
}

double SceneScale::Fraction(double units) const {
  return extent > 0.0 ? units / extent : std::nan("");
}

std::string SceneScale::Describe() const {
  if (source == ScaleSource::kAssumed) {
    return fmt::format(
        "{:.4g} m per unit (assumed: the training centres' extent of {:.4g} units taken as "
        "{:.4g} m)",
        metres_per_unit,
        extent,
        ToMetres(extent));
  }
  return fmt::format("{:.4g} m per unit ({})", metres_per_unit, ScaleSourceName(source));
}

std::string SceneScale::Warning() const {
  if (Known()) return {};
  return fmt::format(
      "the dataset's scale is unknown (not a metric format): metre-valued defaults are scaled by "
      "an assumed {:.4g} m per unit, and errors are reported in scene units and as fractions of "
      "the scene extent ({:.4g} units); --metres-per-unit states the scale",
      metres_per_unit,
      extent);
}

void SceneScaleOptions::Check() const {
  if (!metres_per_unit) return;
  PC_CHECK_INPUT(std::isfinite(*metres_per_unit) && *metres_per_unit > 0.0,
                 "--metres-per-unit must be a finite number of metres > 0 (got {})",
                 *metres_per_unit);
}

SceneScale MakeSceneScale(const std::vector<Pose>& training,
                          bool metric,
                          const SceneScaleOptions& options) {
  options.Check();
  SceneScale scale;
  scale.extent = TrajectoryExtent(training);
  if (options.metres_per_unit) {
    scale.metres_per_unit = *options.metres_per_unit;
    scale.source = ScaleSource::kStated;
  } else if (metric) {
    scale.metres_per_unit = 1.0;
    scale.source = ScaleSource::kMetric;
  } else {
    PC_CHECK_INPUT(scale.extent > 0.0,
                   "the training centres have no extent to assume a scale from (fewer than two "
                   "distinct centres): give --metres-per-unit");
    PC_CHECK_INPUT(std::isfinite(options.typical_extent_m) && options.typical_extent_m > 0.0,
                   "the typical scene extent must be > 0 (got {})",
                   options.typical_extent_m);
    scale.metres_per_unit = options.typical_extent_m / scale.extent;
    scale.source = ScaleSource::kAssumed;
  }
  return scale;
}

}  // namespace posecompass
