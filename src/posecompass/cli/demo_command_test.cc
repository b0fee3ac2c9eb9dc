// posecompass demo --quick end to end (no time assertion: the timing is
// scripts/bench_demo.sh's job), and its bad flags.
#include <nlohmann/json.hpp>

#include "posecompass/cli/cli_test_fixture.h"
#include "posecompass/util/files.h"

namespace posecompass {
namespace {

using Json = nlohmann::json;

class DemoCommandTest : public CliTest {};

TEST_F(DemoCommandTest, QuickDemoComparesNoneRandomAndPoseCompassAndWritesTheReport) {
  ::testing::internal::CaptureStdout();
  const int code = Run({"demo", "--quick", "--out", Path("demo"), "--seed", "1"});
  const std::string out = ::testing::internal::GetCapturedStdout();
  ASSERT_EQ(code, 0) << stderr_;
  EXPECT_NE(out.find("posecompass"), std::string::npos) << out;
  const Json demo = Json::parse(ReadTextFile(dir_ / "demo" / "demo.json"));
  EXPECT_EQ(demo["seeds"], 1);
  // The map-relative arms (the default kind) and the image kind's beside them.
  for (const char* arm : {"baseline",
                          "none",
                          "random",
                          "posecompass",
                          "posecompass-diverse",
                          "oracle-splat",
                          "oracle",
                          "ransac-pnp",
                          "image none",
                          "image random",
                          "image posecompass"}) {
    ASSERT_TRUE(demo["arms"].contains(arm)) << arm;
    const double cm = demo["arms"][arm]["median_translation_cm"]["median"].get<double>();
    const double deg = demo["arms"][arm]["median_rotation_deg"]["median"].get<double>();
    EXPECT_TRUE(cm > 0.0 && cm < 500.0) << arm << " " << cm;
    EXPECT_TRUE(deg > 0.0 && deg < 180.0) << arm << " " << deg;
  }
  // The work folder holds the whole run: a fine-tuned model per arm, the report.
  const std::filesystem::path work = dir_ / "demo" / "work";
  for (const char* file : {"models/baseline.pt",
                           "models/none.pt",
                           "models/random.pt",
                           "models/posecompass.pt",
                           "models/posecompass-diverse.pt",
                           "models/oracle-splat.pt",
                           "models/oracle.pt",
                           "zero_shot.csv",
                           "report.html",
                           "results.json"}) {
    EXPECT_TRUE(std::filesystem::exists(work / file)) << file;
  }
  const Json results = Json::parse(ReadTextFile(work / "results.json"));
  EXPECT_EQ(results["finetune"]["posecompass"]["synthetic_frames"],
            results["training_frames"]);  // K = N
  EXPECT_EQ(results["finetune"]["none"]["synthetic_frames"], 0);
  // The oracles take every test pose; the selections say where their views come from.
  EXPECT_EQ(results["finetune"]["oracle"]["synthetic_frames"], results["test_frames"]);
  EXPECT_EQ(results["finetune"]["oracle-splat"]["align"], results["finetune"]["random"]["align"]);
  EXPECT_TRUE(demo["runs"][0]["sources"]["posecompass-diverse"].is_object());
  EXPECT_TRUE(std::filesystem::exists(dir_ / "demo" / "work-image" / "models" / "none.pt"));
  EXPECT_TRUE(std::filesystem::exists(dir_ / "demo" / "run-image.json"));
  EXPECT_NE(out.find("image posecompass"), std::string::npos) << out;
  const std::string html = ReadTextFile(work / "report.html");
  EXPECT_NE(html.find("<td>posecompass</td>"), std::string::npos);
  // The split's coverage (the walk by default) and each arm's errors against it.
  EXPECT_EQ(demo["runs"][0]["test_walk"], "walk");
  const double d_m = demo["runs"][0]["test_to_train_coverage"]["d_m"]["median"].get<double>();
  EXPECT_NEAR(results["test_to_train_coverage"]["d_m"]["median"].get<double>(), d_m, 1e-12);
  EXPECT_EQ(results["error_by_coverage"]["posecompass"]["training"].size(), 5u);
  EXPECT_EQ(results["error_by_coverage"]["posecompass"]["selected"].size(), 5u);
  EXPECT_TRUE(results["error_by_coverage"]["none"]["selected"].is_null());
  EXPECT_NE(html.find("<h3>Error against coverage</h3>"), std::string::npos);

  // run.json reruns the same run: every stage is skipped but the dataset reader.
  ::testing::internal::CaptureStdout();
  const int rerun = Run({"run", Path("demo/run.json")});
  const std::string summary = ::testing::internal::GetCapturedStdout();
  ASSERT_EQ(rerun, 0) << stderr_;
  EXPECT_NE(summary.find("1 stages ran"), std::string::npos) << summary;
}

TEST_F(DemoCommandTest, BadFlagsAreOneLineErrors) {
  ExpectError({"demo", "--quick", "--out", Path("d"), "--seeds", "0"}, "--seeds");
  ExpectError({"demo", "--quick", "--out", Path("d"), "--threads", "-1"}, "--threads");
  // --recheck needs a finished run in --out.
  ExpectError({"demo", "--quick", "--out", Path("empty"), "--recheck"}, "--recheck");
  ExpectError({"demo", "--quick", "--out", Path("d"), "--test-walk", "shifted"}, "--test-walk");
}

}  // namespace
}  // namespace posecompass
