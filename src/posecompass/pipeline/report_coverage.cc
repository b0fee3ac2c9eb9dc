// The report's coverage parts: the split's test-to-train coverage, each arm's
// errors binned by the distance of its test frames to the nearest training
// (and selected) pose, and the cumulative error curves (inline SVG).
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_map>

#include "posecompass/eval/coverage.h"
#include "posecompass/pipeline/report.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

using Json = nlohmann::ordered_json;

// A categorical palette (matplotlib's tab10), one colour per arm.
constexpr std::array<const char*, 10> kArmColours = {"#1f77b4",
                                                     "#ff7f0e",
                                                     "#2ca02c",
                                                     "#d62728",
                                                     "#9467bd",
                                                     "#8c564b",
                                                     "#e377c2",
                                                     "#7f7f7f",
                                                     "#bcbd22",
                                                     "#17becf"};

std::string Figure(const Json& value, int digits = 3) {
  if (!value.is_number()) return "-";
  const double number = value.get<double>();
  return std::isfinite(number) ? fmt::format("{:.{}g}", number, digits) : "-";
}

std::vector<double> Doubles(const Json& array) {
  std::vector<double> values;
  for (const Json& value : array) values.push_back(value.get<double>());
  return values;
}

std::string BinLabel(const Json& bin) {
  const double low = bin["low_m"].get<double>();
  if (bin["high_m"].is_null()) return fmt::format("&#8805;{:g}", low);
  return fmt::format("{:g}-{:g}", low, bin["high_m"].get<double>());
}

std::string SvgOpen(int width, int height, const char* kind) {
  return fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0}\" height=\"{1}\" viewBox=\"0 0 {0} "
      "{1}\" class=\"{2}\">\n<rect x=\"0\" y=\"0\" width=\"{0}\" height=\"{1}\" fill=\"#fafafa\" "
      "stroke=\"#ccc\"/>\n",
      width,
      height,
      kind);
}

std::string Legend(const Json& labels) {
  std::string html = "<p class=\"legend\">";
  size_t i = 0;
  for (const auto& [label, unused] : labels.items()) {
    html += fmt::format("<span style=\"color:{}\">&#9644; {}</span> ",
                        kArmColours[i++ % kArmColours.size()],
                        EscapeHtml(label));
  }
  return html + "</p>\n";
}

// Median `metric` per bin (x: the bins, y: linear from 0), one line per arm.
std::string BinsSvg(const Json& by_arm,
                    const char* key,
                    const char* metric,
                    const std::string& title) {
  constexpr int kWidth = 360, kHeight = 220, kLeft = 44, kRight = 12, kTop = 26, kBottom = 34;
  double peak = 0.0;
  size_t bins = 0;
  for (const auto& [label, entry] : by_arm.items()) {
    if (!entry[key].is_array()) continue;
    bins = std::max(bins, entry[key].size());
    for (const Json& bin : entry[key]) {
      if (bin[metric].is_number()) peak = std::max(peak, bin[metric].get<double>());
    }
  }
  if (bins == 0) return "";
  peak = peak > 0.0 ? 1.1 * peak : 1.0;
  const double step = (kWidth - kLeft - kRight) / static_cast<double>(bins);
  const auto x = [&](size_t b) { return kLeft + step * (static_cast<double>(b) + 0.5); };
  const auto y = [&](double v) { return kTop + (kHeight - kTop - kBottom) * (1.0 - v / peak); };
  std::string svg = SvgOpen(kWidth, kHeight, "bins");
  svg += fmt::format("<text x=\"8\" y=\"16\" font-size=\"12\">{}</text>\n", EscapeHtml(title));
  svg += fmt::format(
      "<line x1=\"{0}\" y1=\"{1}\" x2=\"{0}\" y2=\"{2:.1f}\" stroke=\"#444\"/>\n"
      "<line x1=\"{0}\" y1=\"{2:.1f}\" x2=\"{3}\" y2=\"{2:.1f}\" stroke=\"#444\"/>\n"
      "<text x=\"{4}\" y=\"{5:.1f}\" font-size=\"10\" text-anchor=\"end\">{6}</text>\n"
      "<text x=\"{4}\" y=\"{2:.1f}\" font-size=\"10\" text-anchor=\"end\">0</text>\n",
      kLeft,
      kTop,
      y(0.0),
      kWidth - kRight,
      kLeft - 4,
      y(peak) + 8,
      Figure(peak));
  const Json* any = nullptr;
  for (const auto& [label, entry] : by_arm.items()) {
    if (entry[key].is_array() && entry[key].size() == bins) any = &entry[key];
  }
  for (size_t b = 0; any != nullptr && b < bins; ++b) {
    svg += fmt::format(
        "<text x=\"{:.1f}\" y=\"{}\" font-size=\"10\" text-anchor=\"middle\">{}"
        "</text>\n",
        x(b),
        kHeight - kBottom + 14,
        BinLabel((*any)[b]));
  }
  svg += fmt::format(
      "<text x=\"{}\" y=\"{}\" font-size=\"10\" text-anchor=\"middle\">d_m to the nearest {} "
      "pose (m)</text>\n",
      (kLeft + kWidth - kRight) / 2,
      kHeight - 6,
      key);
  size_t arm = 0;
  for (const auto& [label, entry] : by_arm.items()) {
    const char* colour = kArmColours[arm++ % kArmColours.size()];
    if (!entry[key].is_array()) continue;
    std::string d;
    for (size_t b = 0; b < entry[key].size(); ++b) {
      const Json& value = entry[key][b][metric];
      if (!value.is_number()) continue;  // an empty bin breaks no line: it is skipped
      d += fmt::format("{}{:.1f},{:.1f}", d.empty() ? "M" : " L", x(b), y(value.get<double>()));
      svg += fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"2.5\" fill=\"{}\"/>\n",
                         x(b),
                         y(value.get<double>()),
                         colour);
    }
    if (!d.empty()) {
      svg += fmt::format(
          "<path d=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.5\"/>\n", d, colour);
    }
  }
  return svg + "</svg>\n";
}

// The fraction of test frames with a translation error below x (x on a log
// axis in cm, from 0.1 cm to the decade above the largest error), one step
// curve per arm.
std::string CumulativeSvg(const Json& eval_frames) {
  constexpr int kWidth = 520, kHeight = 260, kLeft = 44, kRight = 14, kTop = 26, kBottom = 36;
  double largest = 1.0;
  for (const auto& [label, frames] : eval_frames.items()) {
    // An arm in scene units (an assumed scale) has no centimetres to plot.
    if (!frames.contains("translation_cm")) continue;
    for (const double e : Doubles(frames["translation_cm"])) largest = std::max(largest, e);
  }
  const double low = -1.0;  // log10 of 0.1 cm
  const double high = std::ceil(std::log10(largest) + 1e-9);
  const auto x = [&](double cm) {
    const double t = (std::log10(std::max(cm, 0.1)) - low) / (high - low);
    return kLeft + (kWidth - kLeft - kRight) * std::clamp(t, 0.0, 1.0);
  };
  const auto y = [&](double fraction) {
    return kTop + (kHeight - kTop - kBottom) * (1 - fraction);
  };
  std::string svg = SvgOpen(kWidth, kHeight, "cumulative");
  svg +=
      "<text x=\"8\" y=\"16\" font-size=\"12\">fraction of test frames with translation error "
      "below x</text>\n";
  for (int decade = static_cast<int>(low); decade <= static_cast<int>(high); ++decade) {
    const double cm = std::pow(10.0, decade);
    svg += fmt::format(
        "<line x1=\"{0:.1f}\" y1=\"{1}\" x2=\"{0:.1f}\" y2=\"{2:.1f}\" stroke=\"#ddd\"/>\n"
        "<text x=\"{0:.1f}\" y=\"{3}\" font-size=\"10\" text-anchor=\"middle\">{4:g}</text>\n",
        x(cm),
        kTop,
        y(0.0),
        kHeight - kBottom + 14,
        cm);
  }
  for (const double fraction : {0.0, 0.5, 1.0}) {
    svg += fmt::format(
        "<line x1=\"{0}\" y1=\"{1:.1f}\" x2=\"{2}\" y2=\"{1:.1f}\" stroke=\"#ddd\"/>\n"
        "<text x=\"{3}\" y=\"{4:.1f}\" font-size=\"10\" text-anchor=\"end\">{5:g}</text>\n",
        kLeft,
        y(fraction),
        kWidth - kRight,
        kLeft - 4,
        y(fraction) + 3,
        fraction);
  }
  svg += fmt::format(
      "<text x=\"{}\" y=\"{}\" font-size=\"10\" text-anchor=\"middle\">translation error x "
      "(cm, log scale)</text>\n",
      (kLeft + kWidth - kRight) / 2,
      kHeight - 6);
  size_t arm = 0;
  for (const auto& [label, frames] : eval_frames.items()) {
    const char* colour = kArmColours[arm++ % kArmColours.size()];
    if (!frames.contains("translation_cm")) continue;
    std::vector<double> errors = Doubles(frames["translation_cm"]);
    if (errors.empty()) continue;
    std::sort(errors.begin(), errors.end());
    const double n = static_cast<double>(errors.size());
    std::string d = fmt::format("M{:.1f},{:.1f}", x(0.1), y(0.0));
    for (size_t i = 0; i < errors.size(); ++i) {
      d += fmt::format(" H{:.1f} V{:.1f}", x(errors[i]), y(static_cast<double>(i + 1) / n));
    }
    d += fmt::format(" H{}", kWidth - kRight);
    svg += fmt::format(
        "<path d=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.5\"/>\n", d, colour);
  }
  return svg + "</svg>\n";
}

std::string CoverageTable(const Json& coverage) {
  std::string html =
      "<table class=\"coverage\"><tr><th>test to training</th><th>p10</th><th>median</th>"
      "<th>p90</th></tr>\n";
  for (const auto& [key, name] :
       {std::pair{"d_m", "d_m (m)"},
        std::pair{"centre_cm", "nearest centre (cm)"},
        std::pair{"rotation_deg", "rotation to the d_m-nearest pose (deg)"}}) {
    const Json& spread = coverage[key];
    html += fmt::format("<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
                        name,
                        Figure(spread["p10"]),
                        Figure(spread["median"]),
                        Figure(spread["p90"]));
  }
  return html + "</table>\n";
}

// Count and median errors per bin and arm, for the nearest training pose.
std::string BinsTable(const Json& by_arm) {
  std::string header;
  std::string rows;
  for (const auto& [label, entry] : by_arm.items()) {
    if (!entry["training"].is_array()) continue;
    if (header.empty()) {
      header = "<table class=\"bins\"><tr><th>model \\ d_m to nearest training (m)</th>";
      for (const Json& bin : entry["training"]) header += "<th>" + BinLabel(bin) + "</th>";
      header += "</tr>\n";
    }
    rows += "<tr><td>" + EscapeHtml(label) + "</td>";
    for (const Json& bin : entry["training"]) {
      rows += bin["count"].get<size_t>() == 0 ? std::string("<td>-</td>")
                                              : fmt::format("<td>{}: {} cm, {} deg</td>",
                                                            bin["count"].get<size_t>(),
                                                            Figure(bin["median_translation_cm"]),
                                                            Figure(bin["median_rotation_deg"]));
    }
    rows += "</tr>\n";
  }
  return header.empty() ? "" : header + rows + "</table>\n";
}

}  // namespace

Json ErrorByCoverageJson(const ReportData& data) {
  Json by_arm = Json::object();
  if (!data.eval_frames.is_object() || data.test.empty() || data.train.empty()) return by_arm;
  PC_CHECK_INPUT(data.test_names.size() == data.test.size(),
                 "report: {} test names for {} test poses",
                 data.test_names.size(),
                 data.test.size());
  std::unordered_map<std::string, size_t> test_index;
  for (size_t i = 0; i < data.test_names.size(); ++i) test_index.emplace(data.test_names[i], i);
  const std::vector<NearestPose> to_train = NearestPoses(data.test, data.train);
  for (const auto& [label, frames] : data.eval_frames.items()) {
    // Bins in metres need the scale: an arm in scene units is left out.
    if (!frames.contains("translation_cm")) continue;
    const std::vector<double> translation = Doubles(frames["translation_cm"]);
    const std::vector<double> rotation = Doubles(frames["rotation_deg"]);
    std::vector<Pose> poses;
    std::vector<double> train_distance;
    for (const Json& name : frames["names"]) {
      const auto found = test_index.find(name.get<std::string>());
      PC_CHECK_INPUT(found != test_index.end(),
                     "eval_frames.json: frame '{}' of '{}' is not in test.csv",
                     name.get<std::string>(),
                     label);
      poses.push_back(data.test[found->second]);
      train_distance.push_back(to_train[found->second].distance_m);
    }
    const auto tuned = data.finetune.find(label);
    const std::string strategy =
        tuned != data.finetune.end() ? tuned->second.value("strategy", label) : label;
    Json entry = {
        {"strategy", strategy},
        {"training", ErrorBinsJson(BinErrorsByDistance(train_distance, translation, rotation))},
        {"selected", Json()}};
    const auto selected = data.selected.find(strategy);
    if (selected != data.selected.end() && !selected->second.poses.empty() && !poses.empty()) {
      std::vector<double> selected_distance;
      for (const NearestPose& nearest : NearestPoses(poses, selected->second.poses)) {
        selected_distance.push_back(nearest.distance_m);
      }
      entry["selected"] =
          ErrorBinsJson(BinErrorsByDistance(selected_distance, translation, rotation));
    }
    by_arm[label] = entry;
  }
  return by_arm;
}

std::string CoverageSectionsHtml(const ReportData& data, const Json& results) {
  std::string html = "<h3>Test-to-train coverage</h3>\n";
  const Json coverage = results.value("test_to_train_coverage", Json());
  if (coverage.is_object() && coverage.contains("d_m")) {
    html += CoverageTable(coverage);
    html += fmt::format(
        "<p>Each of the {} test poses against its nearest of the {} training poses under d_m = "
        "centre distance + 0.3 m per radian of rotation (the centre figure: the nearest training "
        "centre on its own). For reference, {}.</p>\n",
        coverage.value("test_frames", 0),
        coverage.value("train_frames", 0),
        kSevenScenesCoverageText);
  } else {
    html += "<p>No test split was read.</p>\n";
  }
  const Json by_arm = results.value("error_by_coverage", Json::object());
  if (by_arm.empty()) return html;
  html +=
      "<h3>Error against coverage</h3>\n<p>Each arm's test frames binned by their d_m to the "
      "nearest training pose, and to the nearest pose the arm's strategy selected (bins [0, 0.1), "
      "[0.1, 0.2), [0.2, 0.3), [0.3, 0.5), &#8805;0.5 m); the median error per bin (an empty bin "
      "has no point).</p>\n";
  for (const char* key : {"training", "selected"}) {
    html += "<div>\n";
    html += BinsSvg(by_arm, key, "median_translation_cm", "median translation error (cm)");
    html += BinsSvg(by_arm, key, "median_rotation_deg", "median rotation error (deg)");
    html += "</div>\n";
  }
  html += Legend(by_arm) + BinsTable(by_arm);
  html += "<h3>Cumulative translation error</h3>\n" + CumulativeSvg(data.eval_frames) +
          Legend(data.eval_frames);
  return html;
}

}  // namespace posecompass
