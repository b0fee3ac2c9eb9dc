#include "posecompass/pipeline/run_config.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "posecompass/pipeline/report.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

TEST(RunConfigTest, ParsesEveryFieldAndKeepsDefaults) {
  const Json config = {
      {"train", "/data/train"},
      {"predictions", "/data/pred.csv"},
      {"splat", "/data/scene.ply"},
      {"seed", 7},
      {"candidates", {{"pool_size", 500}, {"max_translation", 0.1}}},
      {"score", {{"knn", 8}}},
      {"select", {{"k", 20}, {"strategies", {"random", "diff+gs", "diff+nov+gs"}}}},
      {"eval", {{"predictions", {{"posecompass", "/data/p.csv"}}}}}};
  const RunConfig parsed = ParseRunConfig(config, "config.json");
  EXPECT_EQ(parsed.train, "/data/train");
  EXPECT_EQ(parsed.seed, 7u);
  EXPECT_EQ(parsed.candidates.pool_size, 500);
  EXPECT_EQ(parsed.score.knn, 8u);
  EXPECT_EQ(parsed.select.k, 20);
  ASSERT_EQ(parsed.select.strategies.size(), 3u);
  EXPECT_EQ(parsed.select.strategies[1], Strategy::kDiffGs);
  EXPECT_EQ(parsed.select.strategies[2], Strategy::kPoseCompass);
  EXPECT_EQ(parsed.eval.predictions.at("posecompass"), "/data/p.csv");
  const CandidateOptions candidates = parsed.candidates.Resolve(parsed.seed);
  EXPECT_DOUBLE_EQ(candidates.max_translation, 0.1);
  EXPECT_DOUBLE_EQ(candidates.max_rotation_deg, 10.0);  // the indoor preset
  EXPECT_EQ(candidates.seed, 7u);
  EXPECT_DOUBLE_EQ(parsed.select.value.gamma, 2.0);
}

TEST(RunConfigTest, ParsesTheRegressorFieldsAndTheTable3List) {
  const Json config = {
      {"train", "/data/train"},
      {"splat", "/data/scene.ply"},
      {"select", {{"strategies", {"table3"}}}},
      {"model", {{"enabled", true}, {"epochs", 12}, {"folds", 3}}},
      {"align", {{"method", "histogram"}}},
      {"finetune", {{"budgets", {0.2, 0.5, 1, 2}}, {"real_fractions", {0.5}}, {"raw", true}}}};
  const RunConfig parsed = ParseRunConfig(config, "config.json");
  EXPECT_EQ(parsed.select.strategies, AllStrategies());
  EXPECT_EQ(parsed.select.strategies.front(), Strategy::kNone);
  EXPECT_EQ(parsed.model.training.epochs, 12);
  EXPECT_EQ(parsed.model.folds.folds, 3);
  EXPECT_EQ(parsed.align.method, AlignMethod::kHistogram);
  EXPECT_EQ(parsed.finetune.budgets, (std::vector<double>{0.2, 0.5, 1.0, 2.0}));
  EXPECT_EQ(parsed.finetune.real_fractions, (std::vector<double>{0.5}));
  EXPECT_TRUE(parsed.finetune.raw);
  // select keeps the largest budget's K: 2 N.
  EXPECT_EQ(parsed.SelectionSize(100), 200u);
  // Flags set the lists too.
  Json flags = {{"train", "/t"}};
  for (const ConfigField& field : RunConfigFields()) {
    if (std::string(field.key) == "finetune.budgets") SetConfigField(field, "0.5,1", &flags);
  }
  EXPECT_EQ(flags["finetune"]["budgets"], Json({0.5, 1.0}));
}

void ExpectError(const Json& config, const std::string& expected) {
  try {
    ParseRunConfig(config, "config.json");
    FAIL() << "accepted " << config.dump();
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find(expected), std::string::npos) << error.what();
  }
}

TEST(RunConfigTest, RejectsBadFieldsNamingThem) {
  ExpectError({{"train", "t"}, {"candidates", {{"pool_sise", 5}}}}, "candidates.pool_sise");
  ExpectError({{"train", "t"}, {"score", {{"knn", "eight"}}}}, "score.knn");
  ExpectError({{"train", "t"}, {"score", {{"knn", 2.5}}}}, "score.knn");
  ExpectError({{"train", "t"}, {"select", {{"strategies", {"best"}}}}}, "unknown strategy 'best'");
  ExpectError({{"train", "t"}, {"select", {{"strategies", {"diff"}}}}}, "needs f_diff");
  ExpectError({{"train", "t"}, {"select", {{"strategies", {"nov+gs"}}}}}, "needs f_gs");
  ExpectError({{"train", "t"}, {"select", {{"strategies", {"none"}}}}}, "needs the regressor");
  ExpectError({{"train", "t"}, {"model", {{"enabled", true}}}}, "give 'splat'");
  ExpectError({{"train", "t"},
               {"splat", "s.ply"},
               {"model", {{"enabled", true}}},
               {"finetune", {{"budgets", {-1}}}}},
              "finetune.budgets");
  ExpectError({{"train", "t"},
               {"splat", "s.ply"},
               {"model", {{"enabled", true}}},
               {"align", {{"method", "difix"}}}},
              "align.method");
  ExpectError({{"train", "t"}, {"finetune", {{"budgets", "1"}}}}, "finetune.budgets");
  ExpectError({{"train", "t"}, {"select", {{"strategies", {"nov", "nov"}}}}}, "twice");
  ExpectError({{"train", "t"}, {"candidates", {{"preset", "space"}}}}, "candidates.preset");
  ExpectError(Json::object(), "train");
  ExpectError({{"train", "t"}, {"metres_per_unit", 0}}, "metres_per_unit");
  ExpectError({{"train", "t"}, {"metres_per_unit", -1}}, "metres_per_unit");
  ExpectError({{"train", "t"}, {"metres_per_unit", "half"}}, "metres_per_unit");
}

// metres_per_unit: unset by default (1 for metric data, else the rule), read and written back.
TEST(RunConfigTest, MetresPerUnitIsOptionalAndRoundTrips) {
  EXPECT_FALSE(RunConfig{}.metres_per_unit.has_value());
  const RunConfig parsed = ParseRunConfig({{"train", "t"}, {"metres_per_unit", 0.25}}, "c.json");
  ASSERT_TRUE(parsed.metres_per_unit.has_value());
  EXPECT_EQ(*parsed.metres_per_unit, 0.25);
  EXPECT_EQ(RunConfigJson(parsed)["metres_per_unit"], 0.25);
  EXPECT_FALSE(
      RunConfigJson(ParseRunConfig({{"train", "t"}}, "c.json")).contains("metres_per_unit"));
}

TEST(RunConfigTest, EveryFieldHasAFlagThatSetsIt) {
  Json config = {{"train", "t"}};
  for (const ConfigField& field : RunConfigFields()) {
    EXPECT_TRUE(std::string(field.flag).starts_with("--")) << field.key;
    EXPECT_GT(std::string(field.help).size(), 5u) << field.key;
  }
  const auto find = [](const std::string& flag) {
    for (const ConfigField& field : RunConfigFields()) {
      if (flag == field.flag) return field;
    }
    throw std::runtime_error(flag);
  };
  SetConfigField(find("--pool-size"), "321", &config);
  SetConfigField(find("--strategies"), "random,nov", &config);
  SetConfigField(find("--gamma"), "0.5", &config);
  SetConfigField(find("--report"), "false", &config);
  SetConfigField(find("--eval-predictions"), "a=x.csv,b=y.csv", &config);
  const RunConfig parsed = ParseRunConfig(config, "flags");
  EXPECT_EQ(parsed.candidates.pool_size, 321);
  EXPECT_EQ(parsed.select.strategies.back(), Strategy::kNov);
  EXPECT_DOUBLE_EQ(parsed.select.value.gamma, 0.5);
  EXPECT_FALSE(parsed.report);
  EXPECT_EQ(parsed.eval.predictions.at("b"), fs::absolute("y.csv"));
  EXPECT_THROW(SetConfigField(find("--pool-size"), "12x", &config), InputError);
  EXPECT_THROW(SetConfigField(find("--eval-predictions"), "nolabel", &config), InputError);
}

TEST(RunConfigTest, FilePathsAreRelativeToTheConfigFolder) {
  const TempFolder dir("run_config");
  CreateDirectories(dir / "sub");
  WriteFileAtomic(dir / "sub" / "run.json", R"({"train": "data/train", "work": "out"})");
  const RunConfig parsed = ParseRunConfig(ReadRunConfigJson(dir / "sub" / "run.json"), "run.json");
  EXPECT_EQ(parsed.train, (dir / "sub" / "data" / "train").lexically_normal());
  EXPECT_EQ(parsed.work, (dir / "sub" / "out").lexically_normal());
  WriteFileAtomic(dir / "bad.json", "{\"train\": ");
  EXPECT_THROW(ReadRunConfigJson(dir / "bad.json"), InputError);
}

TEST(ReportHelpersTest, Base64AndEscaping) {
  EXPECT_EQ(Base64(""), "");
  EXPECT_EQ(Base64("f"), "Zg==");
  EXPECT_EQ(Base64("fo"), "Zm8=");
  EXPECT_EQ(Base64("foo"), "Zm9v");
  EXPECT_EQ(Base64("foobar"), "Zm9vYmFy");
  EXPECT_EQ(Base64(std::string("\xff\x00\x10", 3)), "/wAQ");
  EXPECT_EQ(EscapeHtml("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
}

TEST(ReportHelpersTest, HistogramCountsEveryValue) {
  const Histogram histogram = MakeHistogram({0.0, 0.1, 0.5, 1.0, 1.0}, 4);
  ASSERT_EQ(histogram.counts.size(), 4u);
  EXPECT_EQ(histogram.counts[0], 2u);
  EXPECT_EQ(histogram.counts[2], 1u);
  EXPECT_EQ(histogram.counts[3], 2u);  // the top bin is closed
  EXPECT_DOUBLE_EQ(histogram.max, 1.0);
}

}  // namespace
}  // namespace posecompass

namespace posecompass {
namespace {

// A config written as JSON reads back to the same config, and the JSON of a
// config with every path and optional number set holds every field.
TEST(RunConfigJson, RoundTripsEveryField) {
  RunConfig config;
  config.work = "/w";
  config.train = "/data/train";
  config.test = "/data/test";
  config.predictions = "/p.csv";
  config.splat = "/s.ply";
  config.splat_from_world = "/m.txt";
  config.camera = "/c.json";
  config.seed = 9;
  config.metres_per_unit = 0.25;
  config.candidates.max_translation = 0.3;
  config.candidates.max_rotation_deg = 7.0;
  config.candidates.box_margin = 0.1;
  config.score.diff_bandwidth = 0.5;
  config.select.strategies = AllStrategies();
  config.select.k = 17;
  config.eval.predictions["x"] = "/x.csv";
  config.model.enabled = true;
  config.model.baseline = "/b.pt";
  config.model.map_relative.head = "/h.pt";
  config.model.network.backbone_script = "/bb.pt";
  config.model.fold_epochs = 3;
  config.align.method = AlignMethod::kModel;
  config.align.model = "/a.pt";
  config.finetune.budgets = {0.5, 2.0};
  config.finetune.real_fractions = {0.2};
  config.finetune.raw = true;
  config.oracle.enabled = true;
  config.oracle.ground_truth = "/truth.ply";
  const Json json = RunConfigJson(config);
  for (const ConfigField& field : RunConfigFields()) {
    const std::string key = field.key;
    const size_t dot = key.find('.');
    const bool present = dot == std::string::npos
                             ? json.contains(key)
                             : json.contains(key.substr(0, dot)) &&
                                   json[key.substr(0, dot)].contains(key.substr(dot + 1));
    EXPECT_TRUE(present) << key;
  }
  const RunConfig parsed = ParseRunConfig(json, "written");
  EXPECT_EQ(RunConfigJson(parsed), json);
  EXPECT_EQ(parsed.select.strategies, config.select.strategies);
  EXPECT_EQ(parsed.finetune.budgets, config.finetune.budgets);
  EXPECT_EQ(parsed.align.model, config.align.model);
  // Defaults round-trip too (no optional numbers, no empty paths written).
  RunConfig defaults;
  defaults.train = "/t";
  const Json plain = RunConfigJson(defaults);
  EXPECT_FALSE(plain.contains("predictions"));
  EXPECT_FALSE(plain["score"].contains("diff_bandwidth"));
  EXPECT_EQ(RunConfigJson(ParseRunConfig(plain, "written")), plain);
}

TEST(RunConfigTest, ParsesTheOracleAndTheDiverseStrategy) {
  const Json config = {{"train", "/data/train"},
                       {"splat", "/data/scene.ply"},
                       {"select", {{"strategies", {"none", "posecompass-diverse"}}}},
                       {"model", {{"enabled", true}}},
                       {"oracle", {{"enabled", true}, {"ground_truth", "/data/truth.ply"}}}};
  const RunConfig parsed = ParseRunConfig(config, "config.json");
  EXPECT_EQ(parsed.select.strategies.back(), Strategy::kPoseCompassDiverse);
  EXPECT_TRUE(parsed.oracle.enabled);
  EXPECT_EQ(parsed.oracle.ground_truth, "/data/truth.ply");
  EXPECT_EQ(parsed.OracleArms(), (std::vector<std::string>{kOracleSplatArm, kOracleArm}));
  EXPECT_EQ(parsed.RenderedSets(),
            (std::vector<std::string>{"posecompass-diverse", "oracle-splat", "oracle"}));
  EXPECT_EQ(RunConfigJson(parsed)["oracle"]["ground_truth"], "/data/truth.ply");
  // Off by default; on, it needs the regressor stages.
  EXPECT_FALSE(RunConfig{}.oracle.enabled);
  Json no_model = config;
  no_model["model"]["enabled"] = false;
  no_model["select"]["strategies"] = {"random"};
  ExpectError(no_model, "oracle.enabled");
}

// docs/pipeline.md documents every field with its flag.
TEST(RunConfigDocs, EveryFieldAndFlagIsDocumented) {
  const std::string docs =
      ReadTextFile(std::filesystem::path(POSECOMPASS_SOURCE_DIR) / "docs" / "pipeline.md");
  for (const ConfigField& field : RunConfigFields()) {
    EXPECT_NE(docs.find(fmt::format("| `{}` | `{}` |", field.key, field.flag)), std::string::npos)
        << field.key;
  }
}

}  // namespace
}  // namespace posecompass

namespace posecompass {
namespace {

// Enumerations are parsed when the config is read: a typo fails there, naming
// the field, even for a section whose stage would not run.
TEST(RunConfigEnums, ATypoFailsWhenTheConfigIsReadNamingTheField) {
  ExpectError({{"train", "t"}, {"train_format", "sevenscenes"}}, "config.json: train_format");
  ExpectError({{"train", "t"}, {"test_format", "colmpa"}}, "config.json: test_format");
  ExpectError({{"train", "t"}, {"candidates", {{"preset", "space"}}}},
              "config.json: candidates.preset: 'space'");
  ExpectError({{"train", "t"}, {"align", {{"method", "difix"}}}},
              "config.json: align.method: unknown alignment method 'difix'");
  ExpectError({{"train", "t"}, {"align", {{"method", 3}}}}, "'align.method' must be a string");
  const RunConfig parsed = ParseRunConfig({{"train", "t"},
                                           {"train_format", "7scenes"},
                                           {"candidates", {{"preset", "outdoor"}}},
                                           {"align", {{"method", "learned"}}}},
                                          "config.json");
  EXPECT_EQ(parsed.train_format, DatasetFormat::kSevenScenes);
  EXPECT_EQ(parsed.candidates.preset, CandidatePreset::kOutdoor);
  EXPECT_EQ(parsed.align.method, AlignMethod::kLearned);
  EXPECT_DOUBLE_EQ(parsed.candidates.Resolve(0).max_translation, 1.5);
  const Json written = RunConfigJson(parsed);
  EXPECT_EQ(written["train_format"], "7scenes");
  EXPECT_EQ(written["candidates"]["preset"], "outdoor");
  EXPECT_EQ(written["align"]["method"], "learned");
}

// test_every: the split of `train` and `test` where their format has none of
// its own; at least 2, and a stage setting only where it is not the default.
TEST(RunConfigTestEvery, ReachesBothSplitsAndIsASettingOnlyAwayFromTheDefault) {
  ExpectError({{"train", "t"}, {"test_every", 1}}, "config.json: test_every");
  const RunConfig parsed = ParseRunConfig(
      {{"train", "t"}, {"test", "u"}, {"test_format", "nerf"}, {"test_every", 5}}, "config.json");
  EXPECT_EQ(parsed.TrainDatasetOptions().test_every, 5);
  EXPECT_EQ(parsed.TrainDatasetOptions().split, Split::kTrain);
  EXPECT_EQ(parsed.TestDatasetOptions().test_every, 5);
  EXPECT_EQ(parsed.TestDatasetOptions().split, Split::kTest);
  EXPECT_EQ(parsed.TestDatasetOptions().format, DatasetFormat::kNerf);
  EXPECT_EQ(RunConfigJson(parsed)["test_every"], 5);
  nlohmann::ordered_json settings;
  AddSplitSettings(parsed, &settings);
  EXPECT_EQ(settings.dump(), R"({"test_every":5})");
  nlohmann::ordered_json none;
  AddSplitSettings(RunConfig{}, &none);
  EXPECT_TRUE(none.is_null() || none.empty()) << none.dump();
  EXPECT_EQ(RunConfig{}.test_every, 8);
}

// finetune.adapt: an enum read from JSON and from --adapt, written back by name;
// frames and map need the map-relative kind and the splat.
TEST(RunConfigAdapt, RoundTripsThroughJsonAndTheFlagAndNeedsTheMapKind) {
  EXPECT_EQ(RunConfig{}.finetune.adapt, AdaptMode::kHead);
  const RunConfig parsed =
      ParseRunConfig({{"train", "t"}, {"finetune", {{"adapt", "frames"}}}}, "config.json");
  EXPECT_EQ(parsed.finetune.adapt, AdaptMode::kFrames);
  const Json written = RunConfigJson(parsed);
  EXPECT_EQ(written["finetune"]["adapt"], "frames");
  EXPECT_EQ(ParseRunConfig(written, "written").finetune.adapt, AdaptMode::kFrames);
  Json config = {{"train", "t"}};
  SetConfigField(RunConfigField("finetune.adapt"), "map", &config);
  EXPECT_EQ(ParseRunConfig(config, "flags").finetune.adapt, AdaptMode::kMap);
  EXPECT_EQ(std::string(RunConfigField("finetune.adapt").flag), "--adapt");
  ExpectError({{"train", "t"}, {"finetune", {{"adapt", "all"}}}},
              "config.json: finetune.adapt: unknown adapt mode 'all'");
  // The regressor stages: frames and map adapt a map-relative model's maps.
  ExpectError({{"train", "t"},
               {"splat", "s.ply"},
               {"model", {{"enabled", true}, {"regressor", "image"}}},
               {"finetune", {{"adapt", "map"}}}},
              "finetune.adapt map: the image regressor");
}

// model.pose: an enum read from JSON and from --pose, written back by name.
TEST(RunConfigPose, RoundTripsThroughJsonAndTheFlag) {
  EXPECT_EQ(RunConfig{}.model.pose, PoseChoice::kHead);
  const RunConfig parsed =
      ParseRunConfig({{"train", "t"}, {"model", {{"pose", "supported"}}}}, "config.json");
  EXPECT_EQ(parsed.model.pose, PoseChoice::kSupported);
  const Json written = RunConfigJson(parsed);
  EXPECT_EQ(written["model"]["pose"], "supported");
  EXPECT_EQ(ParseRunConfig(written, "written").model.pose, PoseChoice::kSupported);
  Json config = {{"train", "t"}};
  SetConfigField(RunConfigField("model.pose"), "supported", &config);
  EXPECT_EQ(ParseRunConfig(config, "flags").model.pose, PoseChoice::kSupported);
  EXPECT_EQ(std::string(RunConfigField("model.pose").flag), "--pose");
  ExpectError({{"train", "t"}, {"model", {{"pose", "pnp"}}}},
              "config.json: model.pose: unknown pose choice 'pnp'");
}

// align.max_pairs has the align module's one rule, applied when the config is read.
TEST(RunConfigAlign, MaxPairsBelowTwoIsRejectedWhenRead) {
  const Json base = {{"train", "t"}, {"splat", "s.ply"}, {"model", {{"enabled", true}}}};
  Json one = base;
  one["align"] = {{"max_pairs", 1}};
  ExpectError(one, "config.json: align.max_pairs must be an integer in [2, 2147483647], not 1");
  Json two = base;
  two["align"] = {{"max_pairs", 2}};
  EXPECT_EQ(ParseRunConfig(two, "config.json").align.max_pairs, 2);
  EXPECT_EQ(AlignOptions::kMinPairs, 2);
}

// A stage's settings take each field's value from the table, under the last part of its key.
TEST(RunConfigSettings, ComeFromTheFieldTable) {
  RunConfig config;
  config.train = "/t";
  config.observability.offset_deg = 3.5;
  config.train_format = DatasetFormat::kColmap;
  nlohmann::ordered_json settings;
  AddConfigSettings(
      config, {"score.gs_offset_deg", "score.diff_bandwidth", "train_format", "seed"}, &settings);
  EXPECT_EQ(settings.dump(),
            R"({"gs_offset_deg":3.5,"diff_bandwidth":null,"train_format":"colmap","seed":0})");
  EXPECT_THROW(AddConfigSettings(config, {"score.nothing"}, &settings), std::logic_error);
}

}  // namespace
}  // namespace posecompass
