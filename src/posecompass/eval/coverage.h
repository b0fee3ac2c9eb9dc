// Test-to-train coverage (DESIGN §5): how far each test pose lies from the
// nearest training pose under d_m = centre distance + 0.3 m per radian of
// rotation, a diagnostic of a split (never used to select); and the test
// errors binned by that distance ("error against coverage").
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "posecompass/geometry/pose.h"
#include "posecompass/geometry/scene_scale.h"

namespace posecompass {

// d_m's weight of the rotation: metres per radian.
inline constexpr double kCoverageMetresPerRadian = 0.3;

// d_m(P, Q) = ||t_P - t_Q|| + 0.3 m * theta(R_P, R_Q), metres (theta the
// geodesic angle in radians, 2 acos |<q_P, q_Q>|).
double CoverageDistance(const Pose& a, const Pose& b);

// One query's nearest reference pose under d_m.
struct NearestPose {
  size_t index = 0;           // into the references; ties go to the lower index
  double distance_m = 0.0;    // d_m, metres
  double centre_m = 0.0;      // ||t_query - t_nearest||, metres
  double rotation_deg = 0.0;  // theta(R_query, R_nearest), degrees
};

// For every query its nearest reference under d_m: exact (brute force with
// the centre distance as a lower bound, so most angles are never computed).
// Lengths are in the poses' units, and `units_per_radian` is d_m's weight of
// the rotation in them (the default: metres, for metric poses). Throws
// InputError when `references` is empty.
std::vector<NearestPose> NearestPoses(const std::vector<Pose>& queries,
                                      const std::vector<Pose>& references,
                                      double units_per_radian = kCoverageMetresPerRadian);

// The 10th percentile, median and 90th percentile of a sample, by linear
// interpolation between order statistics (numpy's default): the q-quantile is
// at position q (n - 1) of the sorted values. NaN for an empty sample.
struct Spread {
  double p10 = 0.0;
  double median = 0.0;
  double p90 = 0.0;
};
Spread SpreadOf(std::vector<double> values);

// The q-quantile (q in [0, 1]) as above.
double Quantile(std::vector<double> values, double q);

// Per test frame: the nearest training pose under d_m (d_m and the rotation
// to it) and, on its own, the distance to the nearest training centre. The
// centre figure is the nearest centre's, not the d_m-nearest pose's, as in the
// figures DESIGN §5 quotes (7-Scenes heads: 9.7 cm to the nearest centre; the
// d_m-nearest poses lie a median 10.5 cm away).
//
// Poses in scene units are measured with d_m's 0.3 m per radian converted to
// them (SceneScale::ToUnits) and every length converted back to metres
// (ToMetres): the same numbers for metric data. With an assumed scale the
// metres are those it assumes, and ToJson / Report give scene units and
// fractions of the scene extent instead.
struct CoverageSummary {
  SceneScale scale;                      // the poses' units
  std::vector<NearestPose> frames;       // [test frames], test order: nearest under d_m
  std::vector<double> nearest_centre_m;  // [test frames] to the nearest training centre, metres
  size_t train_frames = 0;               // the poses they were measured against
  Spread distance_m;                     // of d_m, metres
  Spread centre_cm;                      // of the nearest centre's distance, centimetres
  Spread rotation_deg;                   // of the rotation to the d_m-nearest pose, degrees

  // {"test_frames", "train_frames", "metres_per_radian", "d_m": {p10, median,
  // p90}, "centre_cm": {..}, "rotation_deg": {..}}; with an assumed scale
  // {"test_frames", "train_frames", "units": "scene", "units_per_radian",
  // "scene_extent_units", "d_units", "d_fraction", "centre_units",
  // "centre_fraction", "rotation_deg"}.
  nlohmann::ordered_json ToJson() const;
  // One line: "test-to-train coverage (...): median d_m 0.204 (9.7 cm, 16.7 deg); ..."
  std::string Report() const;
};

// The split's coverage: every test pose against the training poses. Throws
// InputError when either is empty.
CoverageSummary TestToTrainCoverage(const std::vector<Pose>& test,
                                    const std::vector<Pose>& train,
                                    const SceneScale& scale = {});

// 7-Scenes' official splits as a reference range (DESIGN §5), for reports.
inline constexpr const char* kSevenScenesCoverageText =
    "7-Scenes' official splits: median d_m 0.20-0.33 over the seven scenes, centre 9.7-18.4 cm, "
    "rotation 14.9-19.1 deg (chess 0.219 / 10.9 cm / 15.9 deg)";

// Test errors in bins of the test frame's distance to the nearest pose of a set.
struct ErrorBin {
  double low_m = 0.0;   // the bin holds distances in [low_m, high_m)
  double high_m = 0.0;  // +inf for the last bin
  size_t count = 0;
  double median_translation_cm = 0.0;  // NaN when the bin is empty
  double median_rotation_deg = 0.0;
};

// The fixed bin edges of d_m, metres: [0, 0.1), [0.1, 0.2), [0.2, 0.3),
// [0.3, 0.5), [0.5, inf). 7-Scenes' medians fall in the middle bins.
const std::vector<double>& CoverageBinEdges();

// Bins frame i by distance_m[i] (edges ascending, the last bin open above;
// a distance below edges.front() goes to the first bin) and gives each bin its
// count and median errors. The three vectors have one entry per frame; throws
// InputError when their sizes differ or a distance is NaN.
std::vector<ErrorBin> BinErrorsByDistance(const std::vector<double>& distance_m,
                                          const std::vector<double>& translation_cm,
                                          const std::vector<double>& rotation_deg,
                                          const std::vector<double>& edges = CoverageBinEdges());

// [{"low_m", "high_m" (null for +inf), "count", "median_translation_cm",
// "median_rotation_deg" (null when empty)}]. With an assumed `scale` (the
// bins made from its metres): [{"low_units", "high_units", "count",
// "median_translation_units", "median_translation_fraction",
// "median_rotation_deg"}].
nlohmann::ordered_json ErrorBinsJson(const std::vector<ErrorBin>& bins,
                                     const SceneScale& scale = {});
// A few lines: one per bin, "d_m [0.1, 0.2): 12 frames, median 3.21 cm, 1.20 deg"
// (with an assumed scale, the same in scene units).
std::string ErrorBinsReport(const std::vector<ErrorBin>& bins, const SceneScale& scale = {});

}  // namespace posecompass
