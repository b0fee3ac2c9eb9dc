// report.html: inline SVG plots and base64 PNGs, no script.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "posecompass/eval/evaluation.h"
#include "posecompass/pipeline/report.h"

namespace posecompass {
namespace {

using Json = nlohmann::ordered_json;

constexpr const char* kCriterionNames[kCriteria] = {"f_diff", "f_nov", "f_gs"};

// A perceptually ordered colour ramp (dark blue -> teal -> yellow) for t in [0, 1].
std::string RampColor(double t) {
  static constexpr std::array<std::array<double, 3>, 5> kStops = {
      {{68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}}};
  t = std::clamp(std::isfinite(t) ? t : 0.0, 0.0, 1.0) * (kStops.size() - 1);
  const size_t i = std::min(static_cast<size_t>(t), kStops.size() - 2);
  const double f = t - static_cast<double>(i);
  std::array<int, 3> rgb{};
  for (int c = 0; c < 3; ++c) {
    rgb[c] = static_cast<int>(std::lround(kStops[i][c] * (1 - f) + kStops[i + 1][c] * f));
  }
  return fmt::format("#{:02x}{:02x}{:02x}", rgb[0], rgb[1], rgb[2]);
}

std::string Number(double value, int digits = 3) {
  if (!std::isfinite(value)) return "-";
  return fmt::format("{:.{}g}", value, digits);
}

// The two world axes along which the training centres spread most (the view
// "from above" drops the axis of least spread, which is up for hand-held data).
std::array<int, 2> PlanAxes(const std::vector<Pose>& poses) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Pose& pose : poses) mean += pose.translation;
  if (!poses.empty()) mean /= static_cast<double>(poses.size());
  Eigen::Vector3d spread = Eigen::Vector3d::Zero();
  for (const Pose& pose : poses) spread += (pose.translation - mean).cwiseAbs2();
  int least = 0;
  for (int a = 1; a < 3; ++a) least = spread[a] < spread[least] ? a : least;
  std::array<int, 2> axes{};
  int k = 0;
  for (int a = 0; a < 3; ++a) {
    if (a != least) axes[static_cast<size_t>(k++)] = a;
  }
  return axes;
}

class PlanView {
 public:
  PlanView(const ReportData& data, int size) : size_(size) {
    axes_ = PlanAxes(data.train);
    lo_ = {1e300, 1e300};
    hi_ = {-1e300, -1e300};
    const auto grow = [&](const std::vector<Pose>& poses) {
      for (const Pose& pose : poses) {
        for (int k = 0; k < 2; ++k) {
          lo_[k] = std::min(lo_[k], pose.translation[axes_[k]]);
          hi_[k] = std::max(hi_[k], pose.translation[axes_[k]]);
        }
      }
    };
    grow(data.train);
    grow(data.test);
    grow(data.scores.poses);
    range_ = std::max({hi_[0] - lo_[0], hi_[1] - lo_[1], 1e-9});
  }
  double X(const Pose& pose) const {
    return margin_ + (pose.translation[axes_[0]] - lo_[0]) / range_ * (size_ - 2 * margin_);
  }
  // SVG y grows downwards; the second axis is drawn upwards.
  double Y(const Pose& pose) const {
    return size_ - margin_ - (pose.translation[axes_[1]] - lo_[1]) / range_ * (size_ - 2 * margin_);
  }
  const std::array<int, 2>& axes() const { return axes_; }
  double range() const { return range_; }

 private:
  int size_;
  double margin_ = 20.0;
  std::array<int, 2> axes_{};
  std::array<double, 2> lo_{};
  std::array<double, 2> hi_{};
  double range_ = 1.0;
};

std::string TrajectoryPath(const std::vector<Pose>& poses,
                           const PlanView& view,
                           const char* colour) {
  if (poses.empty()) return "";
  std::string d;
  for (size_t i = 0; i < poses.size(); ++i) {
    d += fmt::format("{}{:.1f},{:.1f}", i == 0 ? "M" : " L", view.X(poses[i]), view.Y(poses[i]));
  }
  return fmt::format(
      "<path d=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.5\" opacity=\"0.8\"/>\n",
      d,
      colour);
}

// The strategy whose selection the plan view marks: the full value if present.
std::string MarkedStrategy(const ReportData& data) {
  if (data.selected.count("posecompass") > 0) return "posecompass";
  for (const auto& [name, table] : data.selected) {
    if (name != "random" && !IsOracleSet(name)) return name;
  }
  return data.selected.empty() ? "" : data.selected.begin()->first;
}

std::string PlanSvg(const ReportData& data) {
  constexpr int kSize = 560;
  const PlanView view(data, kSize);
  std::string svg = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0}\" height=\"{0}\" "
      "viewBox=\"0 0 {0} {0}\" class=\"plan\">\n<rect x=\"0\" y=\"0\" width=\"{0}\" "
      "height=\"{0}\" fill=\"#fafafa\" stroke=\"#ccc\"/>\n",
      kSize);
  // At most 4000 candidates drawn (every n-th), so the page stays small.
  const size_t n = data.scores.size();
  const size_t stride = std::max<size_t>(1, (n + 3999) / 4000);
  double vmin = 1e300;
  double vmax = -1e300;
  for (const double v : data.scores.value) {
    vmin = std::min(vmin, v);
    vmax = std::max(vmax, v);
  }
  for (size_t i = 0; i < n; i += stride) {
    const double t = data.scores.value.empty() || vmax <= vmin
                         ? 0.5
                         : (data.scores.value[i] - vmin) / (vmax - vmin);
    svg += fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"1.6\" fill=\"{}\"/>\n",
                       view.X(data.scores.poses[i]),
                       view.Y(data.scores.poses[i]),
                       RampColor(t));
  }
  svg += TrajectoryPath(data.train, view, "#222");
  svg += TrajectoryPath(data.test, view, "#d62728");
  const std::string marked = MarkedStrategy(data);
  if (!marked.empty()) {
    const ScoreTable& selected = data.selected.at(marked);
    for (size_t i = 0; i < selected.size(); i += std::max<size_t>(1, selected.size() / 1000)) {
      svg += fmt::format(
          "<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"3\" fill=\"none\" stroke=\"#ff7f0e\" "
          "stroke-width=\"1\"/>\n",
          view.X(selected.poses[i]),
          view.Y(selected.poses[i]));
    }
  }
  static constexpr const char* kAxisNames = "xyz";
  svg += fmt::format(
      "<text x=\"8\" y=\"{}\" font-size=\"11\">axes {} (right) and {} (up), {} m across</text>\n",
      kSize - 6,
      kAxisNames[view.axes()[0]],
      kAxisNames[view.axes()[1]],
      Number(view.range()));
  svg += "</svg>\n";
  std::string legend =
      "<p class=\"legend\"><span style=\"color:#222\">&#9644; training</span> "
      "<span style=\"color:#d62728\">&#9644; test</span> "
      "<span style=\"color:#21918c\">&#9679; candidates (colour: V, dark low, yellow high)</span>";
  if (!marked.empty()) {
    legend += fmt::format(" <span style=\"color:#ff7f0e\">&#9675; selected by {}</span>",
                          EscapeHtml(marked));
  }
  return svg + legend + "</p>\n";
}

std::string HistogramSvg(const std::string& title, const std::vector<double>& values) {
  constexpr int kWidth = 320;
  constexpr int kHeight = 190;
  constexpr int kPlot = 140;
  const Histogram histogram = MakeHistogram(values, kHistogramBins);
  const size_t peak =
      std::max<size_t>(1, *std::max_element(histogram.counts.begin(), histogram.counts.end()));
  std::string svg = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0}\" height=\"{1}\" viewBox=\"0 0 {0} "
      "{1}\" class=\"histogram\">\n<text x=\"10\" y=\"16\" font-size=\"13\">{2} ({3} "
      "candidates)</text>\n",
      kWidth,
      kHeight,
      EscapeHtml(title),
      values.size());
  const double bar = (kWidth - 20.0) / kHistogramBins;
  for (size_t b = 0; b < histogram.counts.size(); ++b) {
    const double height =
        kPlot * static_cast<double>(histogram.counts[b]) / static_cast<double>(peak);
    svg += fmt::format(
        "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"#3b528b\"/>\n",
        10 + b * bar,
        24 + kPlot - height,
        bar - 1,
        height);
  }
  svg += fmt::format(
      "<line x1=\"10\" y1=\"{0}\" x2=\"{1}\" y2=\"{0}\" stroke=\"#444\"/>\n"
      "<text x=\"10\" y=\"{2}\" font-size=\"11\">{3}</text>\n"
      "<text x=\"{1}\" y=\"{2}\" font-size=\"11\" text-anchor=\"end\">{4}</text>\n</svg>\n",
      24 + kPlot,
      kWidth - 10,
      kHeight - 8,
      Number(histogram.min),
      Number(histogram.max));
  return svg;
}

std::string ImageTag(const ReportData& data, const Json& view, const char* key) {
  if (!view["images"].contains(key)) return "";
  const auto found = data.images.find(view["images"][key].get<std::string>());
  if (found == data.images.end()) return "";
  return fmt::format(
      "<img alt=\"{}\" src=\"data:image/png;base64,{}\"/>", key, Base64(found->second));
}

// Each term of f_gs against the true error of the reconstruction's render
// (reconstruction_check.json "terms"): which parts of f_gs follow it.
std::string TermCorrelationTable(const Json& check) {
  if (!check.contains("terms") || !check["terms"].is_array()) return "";
  std::string html =
      "<table><tr><th>term</th><th>what it is</th><th>median</th><th>Spearman vs PSNR</th>"
      "<th>Spearman vs SSIM</th></tr>\n";
  for (const Json& term : check["terms"]) {
    html += fmt::format("<tr><td>{}{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
                        EscapeHtml(term.value("term", std::string())),
                        term.value("factor", true) ? "" : " (not in f_gs)",
                        EscapeHtml(term.value("meaning", std::string())),
                        Number(term.value("median", 0.0)),
                        Number(term.value("spearman_psnr", 0.0)),
                        Number(term.value("spearman_ssim", 0.0)));
  }
  html += "</table>\n";
  if (check.contains("variants") && check["variants"].is_array()) {
    html += "<p>The variants of f_gs (<code>--gs-variant</code>; the run scored with " +
            EscapeHtml(check.value("variant", std::string("paper"))) + "):";
    for (const Json& variant : check["variants"]) {
      html += fmt::format(" {} {} (SSIM {});",
                          EscapeHtml(variant.value("variant", std::string())),
                          Number(variant.value("spearman_psnr", 0.0)),
                          Number(variant.value("spearman_ssim", 0.0)));
    }
    html += "</p>\n";
  }
  if (check.contains("terms_match_scores") && !check["terms_match_scores"].get<bool>()) {
    html +=
        "<p>The recomputed f_gs differs from scores.csv: the table is not of the run's "
        "scores.</p>\n";
  }
  return html;
}

// The reconstruct stage's figures and its test renders beside the frames.
std::string ReconstructionSection(const ReportData& data) {
  const Json& r = data.reconstruction;
  std::string html =
      fmt::format("<p>Trained on {} frames at {}x{} for {} iterations ({}), {} Gaussians, {} s.",
                  r.value("frames", 0),
                  r.value("width", 0),
                  r.value("height", 0),
                  r.value("iterations", 0),
                  EscapeHtml(r.value("init", std::string())),
                  r.value("gaussians", 0),
                  Number(r.value("seconds", 0.0)));
  if (r.contains("test_psnr")) {
    html += fmt::format(" Test split ({} frames): PSNR {} dB, SSIM {}.",
                        r.value("test_frames", 0),
                        Number(r["test_psnr"].get<double>()),
                        Number(r["test_ssim"].get<double>()));
  }
  html += "</p>\n";
  const Json& c = data.reconstruction_check;
  if (!c.is_null()) {
    html += fmt::format(
        "<p>Against the ground truth at {}x{}: PSNR {} dB over the {} test poses; over {} "
        "candidates (median PSNR {} dB), Spearman's rank correlation between f_gs and the PSNR "
        "of the reconstruction's render: {}.</p>\n",
        c.value("width", 0),
        c.value("height", 0),
        Number(c.value("test_psnr_vs_ground_truth", 0.0)),
        c.value("test_frames", 0),
        c.value("candidates", 0),
        Number(c.value("candidate_psnr_median", 0.0)),
        Number(c.value("spearman_f_gs_psnr", 0.0)));
    html += TermCorrelationTable(c);
  }
  std::string rows;
  for (int i = 0;; ++i) {
    const auto render = data.reconstruction_images.find(fmt::format("test{}_render.png", i));
    const auto frame = data.reconstruction_images.find(fmt::format("test{}_frame.png", i));
    if (render == data.reconstruction_images.end() || frame == data.reconstruction_images.end()) {
      break;
    }
    rows += fmt::format(
        "<tr><td><img alt=\"render\" src=\"data:image/png;base64,{}\"/></td>"
        "<td><img alt=\"frame\" src=\"data:image/png;base64,{}\"/></td></tr>\n",
        Base64(render->second),
        Base64(frame->second));
  }
  if (!rows.empty()) {
    html += "<table class=\"views\"><tr><th>reconstruction</th><th>test frame</th></tr>\n" + rows +
            "</table>\n";
  }
  return html;
}

std::string ViewsSection(const ReportData& data) {
  if (data.views.empty()) return "<p>No renders (the run had no splat).</p>\n";
  std::string html =
      "<table class=\"views\"><tr><th>candidate</th><th>V</th><th>f_gs</th><th>render</th>"
      "<th>w</th><th>g_hat</th><th>r</th></tr>\n";
  for (const auto& view : data.views) {
    html += fmt::format(
        "<tr><td>{} {}: {}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>"
        "</tr>\n",
        EscapeHtml(view["kind"].get<std::string>()),
        view["place"].get<int>() + 1,
        EscapeHtml(view["name"].get<std::string>()),
        Number(view["value"].get<double>()),
        Number(view["f_gs"].get<double>()),
        ImageTag(data, view, "render"),
        ImageTag(data, view, "w"),
        ImageTag(data, view, "g_hat"),
        ImageTag(data, view, "r"));
  }
  return html + "</table>\n";
}

std::string ResultsSection(const ReportData& data, const Json& results) {
  std::string html =
      "<h3>Selections</h3>\n<table><tr><th>strategy</th><th>K</th><th>mean f_diff</th>"
      "<th>mean f_nov</th><th>mean f_gs</th><th>render s</th>"
      "<th>test to nearest cm</th><th>test to nearest deg</th>"
      "<th>training frames</th><th>most from one</th><th>median d_m to test (m)</th></tr>\n";
  const auto cell = [](const Json& value) {
    return value.is_number() ? Number(value.get<double>()) : std::string("-");
  };
  const auto coverage = [&](const Json& value, const char* key) {
    return value.is_object() ? cell(value[key]) : std::string("-");
  };
  const auto source = [&](const Json& entry, const char* key) {
    if (!entry["sources"].is_object()) return std::string("-");
    const Json& value = entry["sources"][key];
    return value.is_number_integer() ? std::to_string(value.get<long long>()) : cell(value);
  };
  for (const auto& [name, entry] : results["strategies"].items()) {
    html += fmt::format(
        "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>"
        "<td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
        entry.value("oracle", false) ? EscapeHtml(name) + " (test poses)" : EscapeHtml(name),
        entry["k"].get<size_t>(),
        cell(entry["mean_f_diff"]),
        cell(entry["mean_f_nov"]),
        cell(entry["mean_f_gs"]),
        cell(entry["render_seconds"]),
        coverage(entry["test_to_nearest"], "median_cm"),
        coverage(entry["test_to_nearest"], "median_deg"),
        source(entry, "training_frames"),
        source(entry, "most_from_one"),
        source(entry, "median_dm_to_test_m"));
  }
  const Json training = results.value("test_to_nearest_training", Json());
  if (training.is_object()) {
    html += fmt::format(
        "<tr><td>(training frames)</td><td>{}</td><td></td><td></td><td></td><td></td><td>{}</td>"
        "<td>{}</td><td></td><td></td><td></td></tr>\n",
        data.train.size(),
        coverage(training, "median_cm"),
        coverage(training, "median_deg"));
  }
  html +=
      "</table>\n<p>Test to nearest: the median over test poses of the distance to the "
      "nearest selected pose (a diagnostic; nothing is selected on the test split). Training "
      "frames: how many distinct training frames the selected views perturb, and the most "
      "views of one; d_m = centre distance + 0.3 m per radian, from each selected view to its "
      "nearest test pose. Oracle rows are the test poses themselves (diagnostics, not "
      "strategies).</p>\n"
      "<h3>Localization on the test split</h3>\n";
  if (data.eval.empty()) return html + "<p>No predictions were evaluated.</p>\n";
  html +=
      "<table><tr><th>model</th><th>real</th><th>K</th><th>align</th><th>frames</th>"
      "<th>median cm</th><th>median deg</th><th>mean cm</th><th>mean deg</th>";
  for (const RecallThreshold& threshold : RecallThresholds()) {
    html += fmt::format("<th>recall {}</th>", threshold.key);
  }
  html += "<th>render s</th><th>fine-tune s</th></tr>\n";
  for (const auto& [label, summary] : data.eval.items()) {
    const auto tuned = data.finetune.find(label);
    const Json info = tuned != data.finetune.end() ? tuned->second : Json::object();
    const auto text = [&](const char* key) {
      const Json value = info.value(key, Json());
      if (value.is_string()) return EscapeHtml(value.get<std::string>());
      return cell(value);
    };
    html += fmt::format("<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>",
                        EscapeHtml(label),
                        text("real_frames"),
                        text("synthetic_frames"),
                        text("align"),
                        cell(summary["count"]));
    for (const char* key : {"median_translation_cm",
                            "median_rotation_deg",
                            "mean_translation_cm",
                            "mean_rotation_deg"}) {
      html += fmt::format("<td>{}</td>", cell(summary.value(key, Json())));
    }
    for (const RecallThreshold& threshold : RecallThresholds()) {
      const Json recall =
          summary.contains("recall") ? summary["recall"].value(threshold.key, Json()) : Json();
      html += fmt::format("<td>{}</td>", cell(recall));
    }
    const std::string strategy_name = info.value("strategy", label);
    const Json strategy = results["strategies"].value(strategy_name, Json());
    html += fmt::format("<td>{}</td><td>{}</td></tr>\n",
                        strategy.is_object() ? cell(strategy["render_seconds"]) : "-",
                        text("seconds"));
  }
  return html + "</table>\n";
}

std::string StagesSection(const ReportData& data) {
  double longest = 1e-9;
  for (const auto& [name, seconds] : data.stage_seconds) longest = std::max(longest, seconds);
  constexpr int kRow = 22;
  std::string svg = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"520\" height=\"{0}\" viewBox=\"0 0 520 "
      "{0}\" class=\"stages\">\n",
      kRow * data.stage_seconds.size() + 4);
  for (size_t i = 0; i < data.stage_seconds.size(); ++i) {
    const auto& [name, seconds] = data.stage_seconds[i];
    const double y = 2.0 + kRow * static_cast<double>(i);
    svg += fmt::format(
        "<text x=\"0\" y=\"{:.0f}\" font-size=\"12\">{}</text>\n<rect x=\"100\" y=\"{:.0f}\" "
        "width=\"{:.1f}\" height=\"16\" fill=\"#21918c\"/>\n<text x=\"{:.1f}\" y=\"{:.0f}\" "
        "font-size=\"12\">{} s</text>\n",
        y + 13,
        EscapeHtml(name),
        y,
        std::max(1.0, 320.0 * seconds / longest),
        106 + 320.0 * seconds / longest,
        y + 13,
        Number(seconds));
  }
  return svg + "</svg>\n";
}

constexpr const char* kStyle =
    "body{font-family:sans-serif;margin:24px;color:#222;max-width:1150px}"
    "table{border-collapse:collapse;margin:8px 0}td,th{border:1px solid #ccc;padding:3px 7px;"
    "font-size:13px;text-align:right}th{background:#eee}td:first-child{text-align:left}"
    "img{width:160px;image-rendering:pixelated}.legend span{margin-right:14px}"
    "svg{margin:4px}";

}  // namespace

std::string RenderReportHtml(const ReportData& data) {
  const Json results = ResultsJson(data);
  std::string html = fmt::format(
      "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
      "<title>PoseCompass report</title><style>{}</style></head><body>\n"
      "<h1>PoseCompass report</h1>\n<p>{} training frames, {} test frames, {} candidates, {} "
      "strategies.</p>\n",
      kStyle,
      data.train.size(),
      data.test.size(),
      data.scores.size(),
      std::count_if(data.selected.begin(), data.selected.end(), [](const auto& entry) {
        return !IsOracleSet(entry.first);
      }));
  if (!data.reconstruction.is_null()) {
    html += "<h2>Reconstruction</h2>\n" + ReconstructionSection(data);
  }
  html += "<h2>The scene from above</h2>\n" + PlanSvg(data);
  html += "<h2>Ranking criteria</h2>\n<div>\n";
  bool any = false;
  for (int c = 0; c < kCriteria; ++c) {
    const std::vector<double> values = CriterionValues(data.scores, static_cast<Criterion>(c));
    if (values.empty()) continue;
    html += HistogramSvg(kCriterionNames[c], values);
    any = true;
  }
  if (!any) html += "<p>No scores.</p>\n";
  html += "</div>\n<h2>Best and worst ranked candidates</h2>\n" + ViewsSection(data);
  html += "<h2>Results</h2>\n" + ResultsSection(data, results);
  html += CoverageSectionsHtml(data, results);
  html += "<h2>Time per stage</h2>\n" + StagesSection(data);
  html += fmt::format("<p>Total {} s over {} stages.</p>\n</body></html>\n",
                      Number(results["total_seconds"].get<double>()),
                      data.stage_seconds.size());
  return html;
}

}  // namespace posecompass
