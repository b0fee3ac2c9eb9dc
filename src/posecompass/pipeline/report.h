// The run report (DESIGN §8): report.html, one self-contained file (inline
// SVG plots, PNGs as base64 data URIs, no script), and results.json with every
// number it shows. Both are built from the files of a work folder.
#pragma once

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "posecompass/geometry/pose.h"
#include "posecompass/ranking/score_table.h"

namespace posecompass {

struct ReportData {
  std::vector<Pose> train;                     // training poses
  std::vector<Pose> test;                      // test poses (when eval ran)
  std::vector<std::string> test_names;         // [test.size()] their frame names
  ScoreTable scores;                           // every candidate (f_ columns empty before score)
  std::map<std::string, ScoreTable> selected;  // strategy -> its selection, by rank
  nlohmann::ordered_json views;                // views.json: best and worst ranked candidates
  std::map<std::string, std::string> images;   // views/ file name -> PNG bytes
  nlohmann::ordered_json eval;                 // label -> EvalSummary::ToJson()
  // eval_frames.json: label -> {"names", "translation_cm", "rotation_deg"} per frame
  nlohmann::ordered_json eval_frames;
  nlohmann::ordered_json coverage;  // coverage.json (the split's test-to-train coverage), or null
  std::map<std::string, nlohmann::ordered_json> renders;      // strategy -> render.json
  std::map<std::string, nlohmann::ordered_json> finetune;     // label -> finetune/<label>.json
  std::vector<std::pair<std::string, double>> stage_seconds;  // from manifest.json, run order
  nlohmann::ordered_json reconstruction;  // reconstruction.json (the reconstruct stage), or null
  // reconstruction_check.json (the demo: the reconstruction against the ground truth), or null
  nlohmann::ordered_json reconstruction_check;
  // reconstruction_views/ file name -> PNG bytes: test renders beside their frames.
  std::map<std::string, std::string> reconstruction_images;
};

// Counts of values in `bins` equal bins over [min, max] (the top bin is closed).
struct Histogram {
  double min = 0.0;
  double max = 0.0;
  std::vector<size_t> counts;  // [bins]
};
Histogram MakeHistogram(const std::vector<double>& values, int bins);
// The values of a criterion column present in every row (empty when it is absent).
std::vector<double> CriterionValues(const ScoreTable& table, Criterion criterion);
inline constexpr int kHistogramBins = 30;

// Whether a selected/<name>.csv is an oracle arm's (the test poses), not a strategy's.
bool IsOracleSet(const std::string& name);

// Where a selection's views come from (DESIGN §5 "Test-to-train coverage" for
// d_m): how many distinct training frames (the source column) and the most
// from one, and the median over the selected views of d_m = centre distance +
// 0.3 m per radian of rotation to the nearest test pose (metres; NaN without
// test poses or views). Poses in scene units pass d_m's weight in them
// (SceneScale::ToUnits(0.3)); the median is then in scene units.
struct SourceStatistics {
  size_t views = 0;
  size_t training_frames = 0;  // distinct sources
  size_t most_from_one = 0;    // views of the most used source
  double median_dm_to_test = 0.0;
};
SourceStatistics SelectionSources(const ScoreTable& selected,
                                  const std::vector<Pose>& test,
                                  double units_per_radian = 0.3);

// Reads whatever the work folder holds (missing parts stay empty).
ReportData LoadReportData(const std::filesystem::path& work);

// The HTML page.
std::string RenderReportHtml(const ReportData& data);

// Every number of the report: stage times, counts, per-strategy selection
// statistics and render times, the evaluation results, histograms, the views,
// the split's coverage and the errors against it.
nlohmann::ordered_json ResultsJson(const ReportData& data);

// Error against coverage: for every evaluated arm of data.eval_frames, its test
// errors binned (CoverageBinEdges of eval/coverage.h) by each frame's d_m to
// the nearest training pose ("training") and to the nearest pose its strategy
// selected ("selected"; null without a selection): label -> {"strategy",
// "training": ErrorBinsJson, "selected": ErrorBinsJson or null}.
nlohmann::ordered_json ErrorByCoverageJson(const ReportData& data);

// The report's coverage sections: the split's coverage table, the median
// error per bin per arm and the cumulative translation error per arm (inline
// SVG). `results` is ResultsJson(data).
std::string CoverageSectionsHtml(const ReportData& data, const nlohmann::ordered_json& results);

// Standard base64 (RFC 4648, with padding).
std::string Base64(std::string_view bytes);

// Text made safe for HTML element content and attribute values.
std::string EscapeHtml(std::string_view text);

}  // namespace posecompass
