// Loading a work folder for the report, and results.json.
#include "posecompass/pipeline/report.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "posecompass/eval/coverage.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/pipeline/run_config.h"
#include "posecompass/pipeline/stage_runner.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/statistics.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

Json ParseJsonFile(const fs::path& path) {
  try {
    return Json::parse(ReadTextFile(path));
  } catch (const Json::exception& error) {
    ThrowInputError("{}: not valid JSON: {}", path.string(), error.what());
  }
}

// Mean of a criterion over a table's rows, or null when it is absent.
Json MeanOf(const ScoreTable& table, Criterion criterion) {
  const auto& column = table.raw[static_cast<size_t>(criterion)];
  double sum = 0.0;
  size_t count = 0;
  for (const auto& value : column) {
    if (!value) return Json();
    sum += *value;
    ++count;
  }
  return count == 0 ? Json() : Json(sum / static_cast<double>(count));
}

constexpr const char* kCriterionNames[kCriteria] = {"f_diff", "f_nov", "f_gs"};

}  // namespace

Histogram MakeHistogram(const std::vector<double>& values, int bins) {
  Histogram histogram;
  histogram.counts.assign(static_cast<size_t>(bins), 0);
  if (values.empty()) return histogram;
  const auto [low, high] = std::minmax_element(values.begin(), values.end());
  histogram.min = *low;
  histogram.max = *high;
  const double width = (histogram.max - histogram.min) / bins;
  for (const double value : values) {
    int bin = width > 0.0 ? static_cast<int>((value - histogram.min) / width) : 0;
    bin = std::clamp(bin, 0, bins - 1);
    ++histogram.counts[static_cast<size_t>(bin)];
  }
  return histogram;
}

std::vector<double> CriterionValues(const ScoreTable& table, Criterion criterion) {
  std::vector<double> values;
  for (const auto& value : table.raw[static_cast<size_t>(criterion)]) {
    if (!value) return {};
    values.push_back(*value);
  }
  return values;
}

std::string Base64(std::string_view bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t word = static_cast<uint32_t>(static_cast<unsigned char>(bytes[i])) << 16 |
                          static_cast<uint32_t>(static_cast<unsigned char>(bytes[i + 1])) << 8 |
                          static_cast<unsigned char>(bytes[i + 2]);
    for (int shift = 18; shift >= 0; shift -= 6) out += kAlphabet[(word >> shift) & 63];
  }
  const size_t rest = bytes.size() - i;
  if (rest > 0) {
    uint32_t word = static_cast<uint32_t>(static_cast<unsigned char>(bytes[i])) << 16;
    if (rest == 2) word |= static_cast<uint32_t>(static_cast<unsigned char>(bytes[i + 1])) << 8;
    out += kAlphabet[(word >> 18) & 63];
    out += kAlphabet[(word >> 12) & 63];
    out += rest == 2 ? kAlphabet[(word >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

std::string EscapeHtml(std::string_view text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

ReportData LoadReportData(const fs::path& work) {
  ReportData data;
  if (fs::exists(work / "train.csv")) data.train = ReadPoseTable(work / "train.csv").poses;
  if (fs::exists(work / "test.csv")) {
    PoseTable test = ReadPoseTable(work / "test.csv");
    data.test = std::move(test.poses);
    data.test_names = std::move(test.names);
  }
  if (fs::exists(work / "coverage.json")) data.coverage = ParseJsonFile(work / "coverage.json");
  if (fs::exists(work / "eval_frames.json")) {
    data.eval_frames = ParseJsonFile(work / "eval_frames.json");
  }
  if (fs::exists(work / "scores.csv")) {
    data.scores = ReadScoreTable(work / "scores.csv");
  } else if (fs::exists(work / "candidates.csv")) {
    const PoseTable candidates = ReadPoseTable(work / "candidates.csv");
    data.scores.names = candidates.names;
    data.scores.poses = candidates.poses;
  }
  if (fs::is_directory(work / "selected")) {
    for (const auto& entry : fs::directory_iterator(work / "selected")) {
      if (entry.path().extension() != ".csv") continue;
      data.selected[entry.path().stem().string()] = ReadScoreTable(entry.path());
    }
  }
  if (fs::exists(work / "views" / "views.json")) {
    data.views = ParseJsonFile(work / "views" / "views.json");
    for (const auto& view : data.views) {
      for (const auto& [kind, file] : view["images"].items()) {
        const std::string name = file.get<std::string>();
        data.images[name] = ReadTextFile(work / "views" / name);
      }
    }
  }
  if (fs::exists(work / "eval.json")) data.eval = ParseJsonFile(work / "eval.json");
  if (fs::exists(work / "reconstruction_check.json")) {
    data.reconstruction_check = ParseJsonFile(work / "reconstruction_check.json");
  }
  if (fs::exists(work / "reconstruction.json")) {
    data.reconstruction = ParseJsonFile(work / "reconstruction.json");
    if (fs::is_directory(work / "reconstruction_views")) {
      for (const auto& entry : fs::directory_iterator(work / "reconstruction_views")) {
        data.reconstruction_images[entry.path().filename().string()] = ReadTextFile(entry.path());
      }
    }
  }
  if (fs::is_directory(work / "renders")) {
    for (const auto& entry : fs::directory_iterator(work / "renders")) {
      const fs::path info = entry.path() / "render.json";
      if (fs::exists(info)) data.renders[entry.path().filename().string()] = ParseJsonFile(info);
    }
  }
  if (fs::is_directory(work / "finetune")) {
    for (const auto& entry : fs::directory_iterator(work / "finetune")) {
      if (entry.path().extension() != ".json") continue;
      data.finetune[entry.path().stem().string()] = ParseJsonFile(entry.path());
    }
  }
  const Json manifest = ReadManifest(work);
  if (manifest.contains("stages")) {
    for (const auto& [name, entry] : manifest["stages"].items()) {
      if (entry.is_object() && entry.value("done", false)) {
        data.stage_seconds.emplace_back(name, entry.value("seconds", 0.0));
      }
    }
  }
  return data;
}

// How close a pose set comes to the test poses: the median over test poses of
// the distance to the nearest pose of the set (translation in cm, rotation in
// degrees, each nearest on its own). A diagnostic only; nothing selects on it.
// With `scene_units` (a run of an assumed scale) the centre median is scene
// units: "median_cm" is null and "median_units" holds it.
Json TestCoverage(const std::vector<Pose>& test,
                  const std::vector<Pose>& poses,
                  bool scene_units = false) {
  if (test.empty() || poses.empty()) return Json();
  std::vector<double> centres;
  std::vector<double> angles;
  for (const Pose& target : test) {
    double centre = std::numeric_limits<double>::infinity();
    double angle = std::numeric_limits<double>::infinity();
    for (const Pose& pose : poses) {
      centre = std::min(centre, (pose.translation - target.translation).norm());
      angle = std::min(angle, GeodesicAngle(pose.rotation, target.rotation));
    }
    centres.push_back(scene_units ? centre : 100.0 * centre);
    angles.push_back(angle * 180.0 / M_PI);
  }
  if (scene_units) {
    return {
        {"median_cm", Json()}, {"median_units", Median(centres)}, {"median_deg", Median(angles)}};
  }
  return {{"median_cm", Median(centres)}, {"median_deg", Median(angles)}};
}

bool IsOracleSet(const std::string& name) { return name == kOracleSplatArm || name == kOracleArm; }

SourceStatistics SelectionSources(const ScoreTable& selected,
                                  const std::vector<Pose>& test,
                                  double units_per_radian) {
  SourceStatistics statistics;
  statistics.views = selected.size();
  std::unordered_map<std::string, size_t> per_source;
  for (const std::string& source : selected.sources) {
    statistics.most_from_one = std::max(statistics.most_from_one, ++per_source[source]);
  }
  statistics.training_frames = per_source.size();
  std::vector<double> nearest;
  for (const Pose& view : selected.poses) {
    double best = std::numeric_limits<double>::infinity();
    for (const Pose& target : test) {
      best = std::min(best,
                      (view.translation - target.translation).norm() +
                          units_per_radian * GeodesicAngle(view.rotation, target.rotation));
    }
    nearest.push_back(best);
  }
  statistics.median_dm_to_test = test.empty() || nearest.empty()
                                     ? std::numeric_limits<double>::quiet_NaN()
                                     : Median(std::move(nearest));
  return statistics;
}

Json ResultsJson(const ReportData& data) {
  Json results;
  results["training_frames"] = data.train.size();
  results["test_frames"] = data.test.size();
  results["candidates"] = data.scores.size();
  Json stages = Json::array();
  double total = 0.0;
  for (const auto& [name, seconds] : data.stage_seconds) {
    stages.push_back({{"stage", name}, {"seconds", seconds}});
    total += seconds;
  }
  results["stages"] = stages;
  results["total_seconds"] = total;
  Json criteria = Json::object();
  for (int c = 0; c < kCriteria; ++c) {
    criteria[kCriterionNames[c]] = {{"mean_all", MeanOf(data.scores, static_cast<Criterion>(c))}};
  }
  for (int c = 0; c < kCriteria; ++c) {
    const std::vector<double> values = CriterionValues(data.scores, static_cast<Criterion>(c));
    if (values.empty()) continue;
    const Histogram histogram = MakeHistogram(values, kHistogramBins);
    criteria[kCriterionNames[c]]["histogram"] = {
        {"min", histogram.min}, {"max", histogram.max}, {"counts", histogram.counts}};
  }
  results["criteria"] = criteria;
  // A run of an assumed scale (coverage.json in scene units) reports its
  // lengths in scene units: the metre and cm fields are null beside them.
  const bool scene_units = data.coverage.is_object() && data.coverage.contains("units") &&
                           data.coverage["units"] == "scene";
  const double units_per_radian =
      scene_units ? data.coverage.value("units_per_radian", 0.0) : kCoverageMetresPerRadian;
  Json strategies = Json::object();
  for (const auto& [name, table] : data.selected) {
    Json entry = {{"k", table.size()}};
    for (int c = 0; c < kCriteria; ++c) {
      entry[std::string("mean_") + kCriterionNames[c]] = MeanOf(table, static_cast<Criterion>(c));
    }
    const auto render = data.renders.find(name);
    entry["render_seconds"] =
        render != data.renders.end() ? Json(render->second.value("seconds", 0.0)) : Json();
    entry["test_to_nearest"] = TestCoverage(data.test, table.poses, scene_units);
    entry["oracle"] = IsOracleSet(name);
    if (!IsOracleSet(name)) {  // an oracle's views are the test poses: no training frames
      const SourceStatistics sources = SelectionSources(table, data.test, units_per_radian);
      const Json median =
          std::isnan(sources.median_dm_to_test) ? Json() : Json(sources.median_dm_to_test);
      entry["sources"] = {{"training_frames", sources.training_frames},
                          {"most_from_one", sources.most_from_one},
                          {"median_dm_to_test_m", scene_units ? Json() : median}};
      if (scene_units) entry["sources"]["median_dm_to_test_units"] = median;
    } else {
      entry["sources"] = Json();
    }
    strategies[name] = entry;
  }
  results["strategies"] = strategies;
  results["test_to_nearest_training"] = TestCoverage(data.test, data.train, scene_units);
  results["eval"] = data.eval.is_null() ? Json::object() : data.eval;
  if (data.coverage.is_object()) {
    // The summary only; coverage.json holds every frame.
    Json coverage = data.coverage;
    coverage.erase("frames");
    results["test_to_train_coverage"] = coverage;
  }
  results["error_by_coverage"] = ErrorByCoverageJson(data);
  Json finetune = Json::object();
  for (const auto& [label, info] : data.finetune) finetune[label] = info;
  results["finetune"] = finetune;
  if (!data.reconstruction.is_null()) results["reconstruction"] = data.reconstruction;
  if (!data.reconstruction_check.is_null()) {
    results["reconstruction_check"] = data.reconstruction_check;
  }
  Json views = Json::array();
  for (const auto& view : data.views) {
    views.push_back({{"kind", view["kind"]},
                     {"name", view["name"]},
                     {"value", view["value"]},
                     {"f_gs", view["f_gs"]}});
  }
  results["views"] = views;
  return results;
}

}  // namespace posecompass
