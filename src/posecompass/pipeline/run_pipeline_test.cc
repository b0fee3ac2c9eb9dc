// The run pipeline end to end on a generated 7-Scenes dataset, and its report
// opened in headless Chromium (skipped when chromium is absent).
#include "posecompass/pipeline/run_pipeline.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <set>

#include "posecompass/image/image_io.h"
#include "posecompass/io/dataset.h"
#include "posecompass/pipeline/report.h"
#include "posecompass/pipeline/synthetic_dataset.h"
#include "posecompass/ranking/score_table.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

class RunPipelineTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new TempFolder("run_pipeline_test");
    files_ = new SyntheticDatasetFiles(WriteSyntheticSevenScenes(*root_ / "input", {}));
    summary_ = new PipelineSummary(RunPipeline(Config()));
  }
  static void TearDownTestSuite() {
    delete summary_;
    delete files_;
    delete root_;
  }

  static RunConfig Config() {
    RunConfig config;
    config.work = *root_ / "work";
    config.train = files_->dataset;
    config.predictions = files_->train_predictions;
    config.splat = files_->splat;
    config.camera = files_->camera;
    config.candidates.pool_size = 120;
    config.observability.scoring_width = 48;
    config.observability.threads = 2;
    config.render.threads = 2;
    config.render.views = 2;
    config.select.k = 8;
    config.select.strategies = {Strategy::kRandom,
                                Strategy::kPoseCompass,
                                Strategy::kDiff,
                                Strategy::kNovGs,
                                Strategy::kPoseCompassDiverse};
    config.eval.predictions = {{"posecompass", files_->test_predictions},
                               {"random", files_->test_predictions}};
    return config;
  }
  static fs::path Work(const std::string& relative) { return *root_ / "work" / relative; }

  static TempFolder* root_;
  static SyntheticDatasetFiles* files_;
  static PipelineSummary* summary_;
};

TempFolder* RunPipelineTest::root_ = nullptr;
SyntheticDatasetFiles* RunPipelineTest::files_ = nullptr;
PipelineSummary* RunPipelineTest::summary_ = nullptr;

Pose At(double x, double yaw_deg) {
  Pose pose;
  pose.translation = Eigen::Vector3d(x, 0.0, 0.0);
  pose.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()));
  return pose;
}

// The report's test-coverage diagnostic: each nearest distance on its own.
TEST(ReportResults, TestToNearestIsTheMedianNearestCentreAndAngle) {
  ReportData data;
  data.test = {At(0.0, 0.0), At(1.0, 0.0), At(5.0, 0.0)};
  data.train = {At(0.0, 0.0)};
  ScoreTable selected;
  selected.names = {"a", "b"};
  selected.poses = {At(0.3, 10.0), At(2.0, 0.0)};
  data.selected["random"] = selected;
  const auto results = ResultsJson(data);
  // Nearest centres: 0.3, 0.7, 3.0 m (median 70 cm); nearest angles all 0.
  const auto& coverage = results["strategies"]["random"]["test_to_nearest"];
  EXPECT_NEAR(coverage["median_cm"].get<double>(), 70.0, 1e-9);
  EXPECT_NEAR(coverage["median_deg"].get<double>(), 0.0, 1e-6);
  EXPECT_NEAR(results["test_to_nearest_training"]["median_cm"].get<double>(), 100.0, 1e-9);
}

// Error against coverage on hand-made frames: test poses at 0.05, 0.25 and
// 0.6 m from the one training pose (d_m bins 0, 2 and 4); the arm's selection
// lies on the first two test poses.
TEST(ReportResults, ErrorByCoverageBinsEachArmsFrames) {
  ReportData data;
  data.train = {At(0.0, 0.0)};
  data.test = {At(0.05, 0.0), At(0.25, 0.0), At(0.6, 0.0)};
  data.test_names = {"a", "b", "c"};
  ScoreTable selected;
  selected.names = {"s0", "s1"};
  selected.poses = {At(0.05, 0.0), At(0.25, 0.0)};
  data.selected["random"] = selected;
  data.finetune["random arm"] = {{"strategy", "random"}};
  data.eval_frames = {
      {"random arm",
       {{"names", {"c", "a", "b"}},
        {"translation_cm", {30.0, 1.0, 5.0}},
        {"rotation_deg", {3.0, 0.1, 0.5}}}},
      {"baseline",
       {{"names", {"a", "b"}}, {"translation_cm", {2.0, 4.0}}, {"rotation_deg", {0.2, 0.4}}}}};
  const auto results = ResultsJson(data);
  const auto& arm = results["error_by_coverage"]["random arm"];
  EXPECT_EQ(arm["strategy"], "random");
  ASSERT_EQ(arm["training"].size(), 5u);
  EXPECT_EQ(arm["training"][0]["count"], 1);
  EXPECT_DOUBLE_EQ(arm["training"][0]["median_translation_cm"].get<double>(), 1.0);
  EXPECT_EQ(arm["training"][1]["count"], 0);
  EXPECT_TRUE(arm["training"][1]["median_translation_cm"].is_null());
  EXPECT_EQ(arm["training"][2]["count"], 1);
  EXPECT_DOUBLE_EQ(arm["training"][2]["median_rotation_deg"].get<double>(), 0.5);
  EXPECT_EQ(arm["training"][4]["count"], 1);
  EXPECT_DOUBLE_EQ(arm["training"][4]["median_translation_cm"].get<double>(), 30.0);
  // To the selection: 0, 0 and 0.35 m.
  EXPECT_EQ(arm["selected"][0]["count"], 2);
  EXPECT_DOUBLE_EQ(arm["selected"][0]["median_translation_cm"].get<double>(), 3.0);
  EXPECT_EQ(arm["selected"][3]["count"], 1);
  // An arm without a selection has none.
  EXPECT_TRUE(results["error_by_coverage"]["baseline"]["selected"].is_null());
  EXPECT_EQ(results["error_by_coverage"]["baseline"]["training"][2]["count"], 1);
  const std::string html = RenderReportHtml(data);
  EXPECT_NE(html.find("<h3>Error against coverage</h3>"), std::string::npos);
  EXPECT_NE(html.find("class=\"bins\""), std::string::npos);
  EXPECT_NE(html.find("<h3>Cumulative translation error</h3>"), std::string::npos);
  EXPECT_NE(html.find("class=\"cumulative\""), std::string::npos);
  EXPECT_NE(html.find("random arm"), std::string::npos);
  // A frame the test split does not hold is bad input.
  data.eval_frames["baseline"]["names"][0] = "z";
  EXPECT_THROW(ResultsJson(data), InputError);
}

// Where a selection's views come from: distinct sources, the most from one,
// and the median of d_m = centre distance + 0.3 m per radian to the nearest test pose.
TEST(ReportResults, SourceStatisticsCountFramesAndMeasureDmToTheTestPoses) {
  ReportData data;
  data.test = {At(0.0, 0.0), At(10.0, 0.0)};
  data.train = {At(0.0, 0.0)};
  ScoreTable selected;
  selected.names = {"a", "b", "c"};
  selected.sources = {"f1", "f2", "f1"};
  // d_m to the nearest test pose: 0.5; 0.3 * pi/2 (90 deg); 1.0 + 0.3 * pi/6.
  selected.poses = {At(0.5, 0.0), At(10.0, 90.0), At(9.0, 30.0)};
  data.selected["posecompass"] = selected;
  data.selected[kOracleSplatArm] = selected;
  const auto results = ResultsJson(data);
  const auto& sources = results["strategies"]["posecompass"]["sources"];
  EXPECT_EQ(sources["training_frames"], 2);
  EXPECT_EQ(sources["most_from_one"], 2);
  EXPECT_NEAR(sources["median_dm_to_test_m"].get<double>(), 0.5, 1e-9);
  EXPECT_FALSE(results["strategies"]["posecompass"]["oracle"].get<bool>());
  // An oracle's views are the test poses, not perturbed training frames.
  EXPECT_TRUE(results["strategies"][kOracleSplatArm]["oracle"].get<bool>());
  EXPECT_TRUE(results["strategies"][kOracleSplatArm]["sources"].is_null());
  const SourceStatistics none = SelectionSources(selected, {});
  EXPECT_TRUE(std::isnan(none.median_dm_to_test));
  EXPECT_EQ(none.views, 3u);
}

TEST_F(RunPipelineTest, EveryStageRanAndWroteItsOutputs) {
  ASSERT_EQ(summary_->stages.size(), 7u);
  EXPECT_EQ(summary_->Ran(), 7u);
  const ScoreTable scores = ReadScoreTable(Work("scores.csv"));
  EXPECT_EQ(scores.size(), 120u);
  for (int c = 0; c < kCriteria; ++c) {
    ASSERT_EQ(scores.raw[c].size(), 120u);
    EXPECT_TRUE(scores.raw[c][0].has_value()) << c;
  }
  for (const char* strategy : {"random", "posecompass", "diff", "nov+gs", "posecompass-diverse"}) {
    const ScoreTable selected = ReadScoreTable(Work(std::string("selected/") + strategy + ".csv"));
    EXPECT_EQ(selected.size(), 8u) << strategy;
    // A render folder is a dataset: its poses and 64x48 images.
    const Dataset renders = ReadDataset(Work(std::string("renders/") + strategy));
    ASSERT_EQ(renders.frames.size(), 8u);
    const Image image = ReadPng(renders.frames[0].image_path);
    EXPECT_EQ(image.width, 64);
    EXPECT_EQ(image.height, 48);
    EXPECT_EQ(renders.frames[3].name, selected.names[3]);
  }
  const auto posecompass = ReadScoreTable(Work("selected/posecompass.csv"));
  EXPECT_GE(posecompass.value.front(), posecompass.value.back());
  EXPECT_TRUE(fs::exists(Work("views/best-0_I0.png")));
  EXPECT_TRUE(fs::exists(Work("views/worst-1_w.png")));
  const auto eval = nlohmann::json::parse(ReadTextFile(Work("eval.json")));
  EXPECT_EQ(eval["posecompass"]["count"], 10);
  const auto results = nlohmann::json::parse(ReadTextFile(Work("results.json")));
  EXPECT_EQ(results["candidates"], 120);
  EXPECT_EQ(results["strategies"]["diff"]["k"], 8);
  EXPECT_EQ(results["stages"].size(), 6u);  // the report's own time is not known yet
  EXPECT_EQ(results["criteria"]["f_gs"]["histogram"]["counts"].size(), 30u);
  EXPECT_TRUE(results["eval"]["random"]["recall"].contains("5cm_5deg"));
  // The split's coverage (the dataset stage) and the errors against it.
  const auto coverage = nlohmann::json::parse(ReadTextFile(Work("coverage.json")));
  EXPECT_EQ(coverage["test_frames"], 10);
  EXPECT_EQ(coverage["frames"]["d_m"].size(), 10u);
  EXPECT_GT(coverage["d_m"]["median"].get<double>(), 0.0);
  EXPECT_EQ(results["test_to_train_coverage"]["d_m"], coverage["d_m"]);
  EXPECT_FALSE(results["test_to_train_coverage"].contains("frames"));
  const auto frames = nlohmann::json::parse(ReadTextFile(Work("eval_frames.json")));
  EXPECT_EQ(frames["random"]["translation_cm"].size(), 10u);
  size_t binned = 0;
  for (const auto& bin : results["error_by_coverage"]["posecompass"]["training"]) {
    binned += bin["count"].get<size_t>();
  }
  EXPECT_EQ(binned, 10u);
  EXPECT_EQ(results["error_by_coverage"]["posecompass"]["selected"].size(), 5u);
  // The diverse selection starts where the top K starts, and every selection
  // says where its views come from.
  const auto diverse = ReadScoreTable(Work("selected/posecompass-diverse.csv"));
  EXPECT_EQ(diverse.names.front(), posecompass.names.front());
  EXPECT_EQ(std::set<std::string>(diverse.names.begin(), diverse.names.end()).size(), 8u);
  for (const char* strategy : {"random", "posecompass", "posecompass-diverse"}) {
    const auto& sources = results["strategies"][strategy]["sources"];
    ASSERT_TRUE(sources.is_object()) << strategy;
    EXPECT_GE(sources["training_frames"].get<int>(), 1) << strategy;
    EXPECT_LE(sources["training_frames"].get<int>(), 8) << strategy;
    EXPECT_GE(sources["most_from_one"].get<int>(), 1) << strategy;
    EXPECT_GT(sources["median_dm_to_test_m"].get<double>(), 0.0) << strategy;
  }
}

TEST_F(RunPipelineTest, RerunSkipsEverythingButTheDatasetReader) {
  const PipelineSummary again = RunPipeline(Config());
  EXPECT_EQ(again.Ran(), 1u);
  EXPECT_EQ(again.Find("dataset")->outcome, StageOutcome::kRan);
  EXPECT_EQ(again.Find("render")->outcome, StageOutcome::kSkipped);
  EXPECT_EQ(again.Find("report")->outcome, StageOutcome::kSkipped);
}

TEST_F(RunPipelineTest, SelectionSettingRerunsSelectAndLaterStagesOnly) {
  RunConfig config = Config();
  config.select.k = 6;
  const PipelineSummary changed = RunPipeline(config);
  EXPECT_EQ(changed.Find("candidates")->outcome, StageOutcome::kSkipped);
  EXPECT_EQ(changed.Find("score")->outcome, StageOutcome::kSkipped);
  EXPECT_EQ(changed.Find("select")->reason, "settings changed");
  EXPECT_EQ(changed.Find("render")->reason, "inputs changed");
  EXPECT_EQ(changed.Find("eval")->outcome, StageOutcome::kSkipped);
  EXPECT_EQ(ReadScoreTable(Work("selected/random.csv")).size(), 6u);
  EXPECT_EQ(ReadDataset(Work("renders/random")).frames.size(), 6u);
  // A cap per training frame spreads the ranked selections over the path.
  config.select.max_per_source = 1;
  RunPipeline(config);
  for (const char* strategy : {"posecompass", "diff"}) {
    const ScoreTable selected = ReadScoreTable(Work(std::string("selected/") + strategy + ".csv"));
    EXPECT_EQ(selected.size(), 6u) << strategy;
    EXPECT_EQ(std::set<std::string>(selected.sources.begin(), selected.sources.end()).size(), 6u)
        << strategy;
  }
  RunPipeline(Config());  // back to the shared state
}

TEST_F(RunPipelineTest, ReportIsOneSelfContainedPage) {
  const std::string html = ReadTextFile(Work("report.html"));
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("src=\"http"), std::string::npos);
  EXPECT_NE(html.find("data:image/png;base64,"), std::string::npos);
  EXPECT_NE(html.find("<circle"), std::string::npos);
  EXPECT_NE(html.find("recall 5cm_5deg"), std::string::npos);
  EXPECT_NE(html.find("<td>posecompass</td>"), std::string::npos);
  EXPECT_NE(html.find("<h3>Test-to-train coverage</h3>"), std::string::npos);
  EXPECT_NE(html.find("7-Scenes' official splits"), std::string::npos);
  EXPECT_NE(html.find("<h3>Error against coverage</h3>"), std::string::npos);
  EXPECT_NE(html.find("class=\"cumulative\""), std::string::npos);
  EXPECT_NE(html.find("<td>posecompass-diverse</td>"), std::string::npos);
  EXPECT_NE(html.find("<th>most from one</th>"), std::string::npos);
}

size_t Count(const std::string& text, const std::string& what) {
  size_t count = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++count;
  return count;
}

TEST_F(RunPipelineTest, ReportRendersInHeadlessChromium) {
  if (std::system("command -v chromium > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "chromium is not installed (apt-get install chromium)";
  }
  const fs::path out = *root_ / "chromium";
  CreateDirectories(out / "profile");
  const std::string flags = fmt::format(
      "--headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
      "--disable-background-networking --disable-component-update --disable-sync "
      "--user-data-dir={} --enable-logging=stderr --v=0",
      (out / "profile").string());
  const std::string url = "file://" + fs::absolute(Work("report.html")).string();
  const std::string dump = fmt::format("chromium {} --dump-dom {} > {} 2> {}",
                                       flags,
                                       url,
                                       (out / "dom.html").string(),
                                       (out / "dom.log").string());
  ASSERT_EQ(std::system(dump.c_str()), 0) << ReadTextFile(out / "dom.log");
  const std::string dom = ReadTextFile(out / "dom.html");
  const std::string log = ReadTextFile(out / "dom.log");
  EXPECT_GE(Count(dom, "<circle"), 120u);    // candidates and the selected poses
  EXPECT_GE(Count(dom, "<rect"), 3u * 30u);  // three histograms
  EXPECT_GE(Count(dom, "<path"), 2u);        // training and test paths
  EXPECT_GE(Count(dom, "<img"), 16u);        // 4 views x (render, w, g_hat, r)
  EXPECT_EQ(log.find("Uncaught"), std::string::npos) << log;
  EXPECT_EQ(log.find("ERROR:CONSOLE"), std::string::npos) << log;

  const std::string shot = fmt::format(
      "cd {} && chromium {} --screenshot={} --window-size=1200,900 {} > /dev/null 2> {}",
      out.string(),
      flags,
      (out / "shot.png").string(),
      url,
      (out / "shot.log").string());
  ASSERT_EQ(std::system(shot.c_str()), 0) << ReadTextFile(out / "shot.log");
  const Image image = ReadPng(out / "shot.png");
  ASSERT_EQ(image.width, 1200);
  double sum = 0.0;
  double sum2 = 0.0;
  for (const float v : image.data) {
    sum += v;
    sum2 += static_cast<double>(v) * v;
  }
  const double n = static_cast<double>(image.data.size());
  const double variance = sum2 / n - (sum / n) * (sum / n);
  EXPECT_GT(variance, 1e-3) << "the screenshot looks blank";
}

}  // namespace
}  // namespace posecompass
