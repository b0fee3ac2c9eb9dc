// Every value of the run config is range-checked when it is read, from a
// flag (SetConfigField) or from a config file (ReadRunConfigJson, then
// ParseRunConfig), by the one rule of its field in the table; the same rule
// gives the type and range `posecompass run --help` shows.
#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <string>

#include "posecompass/pipeline/run_config.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

using Json = nlohmann::json;

// The message of the InputError that `flag TEXT` gives ("" when it is accepted).
std::string FlagError(const std::string& key, const std::string& text) {
  Json config = {{"train", "t"}};
  try {
    SetConfigField(RunConfigField(key), text, &config);
    ParseRunConfig(config, "flags");
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

// The config of `"KEY": VALUE` (VALUE as JSON text, written as it is).
std::string ConfigText(const std::string& key, const std::string& value) {
  const size_t dot = key.find('.');
  const std::string field =
      dot == std::string::npos
          ? "\"" + key + "\": " + value
          : "\"" + key.substr(0, dot) + "\": {\"" + key.substr(dot + 1) + "\": " + value + "}";
  return "{\"train\": \"t\", " + field + "}";
}

class RunConfigRangeTest : public ::testing::Test {
 protected:
  // The message of the InputError that a config file holding KEY: VALUE
  // gives ("" when it is accepted).
  std::string FileError(const std::string& key, const std::string& value) const {
    WriteFileAtomic(file_, ConfigText(key, value));
    try {
      ParseRunConfig(ReadRunConfigJson(file_), file_.string());
    } catch (const InputError& error) {
      return error.what();
    }
    return "";
  }
  RunConfig FromFile(const std::string& key, const std::string& value) const {
    WriteFileAtomic(file_, ConfigText(key, value));
    return ParseRunConfig(ReadRunConfigJson(file_), file_.string());
  }

  // Expects `value` refused from the flag and from the file, each in a
  // message naming the field (and the flag, or the file) and `expected`.
  void ExpectRefused(const std::string& key,
                     const std::string& value,
                     const std::string& expected) const {
    const std::string flag = FlagError(key, value);
    EXPECT_NE(flag.find(std::string(RunConfigField(key).flag) + ": " + key), std::string::npos)
        << key << " " << value << ": " << flag;
    EXPECT_NE(flag.find(expected), std::string::npos) << key << " " << value << ": " << flag;
    const std::string file = FileError(key, value);
    EXPECT_NE(file.find(file_.string() + ": " + key), std::string::npos)
        << key << " " << value << ": " << file;
    EXPECT_NE(file.find(expected), std::string::npos) << key << " " << value << ": " << file;
    EXPECT_EQ(flag.find('\n'), std::string::npos) << flag;
    EXPECT_EQ(file.find('\n'), std::string::npos) << file;
  }

  const TempFolder dir_{"run_config_range"};
  const std::filesystem::path file_ = dir_ / "run.json";
};

// int fields (select.k >= 0, model.epochs >= 1): too large for an int,
// negative, fractional, past any double.
TEST_F(RunConfigRangeTest, IntFieldsRefuseTooLargeNegativeFractionalAndOverflow) {
  const std::string range = "must be an integer in [0, 2147483647]";
  ExpectRefused("select.k", "4294967297", range + ", not 4294967297");
  ExpectRefused("select.k", "2147483648", range);
  ExpectRefused("select.k", "-1", range + ", not -1");
  ExpectRefused("select.k", "2.5", range + ", not 2.5");
  ExpectRefused("select.k", "1e400", range);
  ExpectRefused("select.k", "-9223372036854775809", range);
  ExpectRefused("model.epochs", "0", "must be an integer in [1, 2147483647], not 0");
  ExpectRefused("reconstruct.sh_degree", "4", "must be an integer in [0, 3], not 4");
  EXPECT_EQ(FlagError("select.k", "2147483647"), "");
  EXPECT_EQ(FromFile("select.k", "2147483647").select.k, 2147483647);
  // Text that is no number at all.
  EXPECT_NE(FlagError("select.k", "many").find("not \"many\""), std::string::npos);
  EXPECT_NE(FileError("select.k", "\"3\"").find("not \"3\""), std::string::npos);
}

// seed, a uint64: negative, past 2^64 - 1, fractional, past any double.
TEST_F(RunConfigRangeTest, TheUnsignedSeedRefusesNegativeTooLargeFractionalAndOverflow) {
  const std::string range = "must be an integer in [0, 18446744073709551615]";
  ExpectRefused("seed", "-1", range + ", not -1");
  ExpectRefused("seed", "18446744073709551616", range);
  ExpectRefused("seed", "2.5", range + ", not 2.5");
  ExpectRefused("seed", "1e400", range);
  EXPECT_EQ(FromFile("seed", "18446744073709551615").seed, std::numeric_limits<uint64_t>::max());
  Json flags = {{"train", "t"}};
  SetConfigField(RunConfigField("seed"), "18446744073709551615", &flags);
  EXPECT_EQ(ParseRunConfig(flags, "flags").seed, std::numeric_limits<uint64_t>::max());
}

// score.knn, a size_t count >= 1: 4294967297 is itself, not 1.
TEST_F(RunConfigRangeTest, TheSizeTCountKeepsLargeValuesAndRefusesTheRest) {
  const std::string range = "must be an integer in [1, 18446744073709551615]";
  ExpectRefused("score.knn", "0", range + ", not 0");
  ExpectRefused("score.knn", "-1", range + ", not -1");
  ExpectRefused("score.knn", "18446744073709551616", range);
  ExpectRefused("score.knn", "2.5", range + ", not 2.5");
  ExpectRefused("score.knn", "1e400", range);
  EXPECT_EQ(FromFile("score.knn", "4294967297").score.knn, size_t{4294967297});
  Json flags = {{"train", "t"}};
  SetConfigField(RunConfigField("score.knn"), "4294967297", &flags);
  EXPECT_EQ(ParseRunConfig(flags, "flags").score.knn, size_t{4294967297});
}

// Floats: NaN and infinities refused (flags; JSON holds neither), 1e400 from
// both, and each field's range.
TEST_F(RunConfigRangeTest, FloatsMustBeFiniteAndInRange) {
  for (const char* text : {"nan", "inf", "-inf", "infinity"}) {
    EXPECT_NE(FlagError("score.gs_offset", text)
                  .find("--gs-offset: score.gs_offset must be a "
                        "finite number"),
              std::string::npos)
        << text;
  }
  ExpectRefused("score.gs_offset", "1e400", "must be a finite number");
  ExpectRefused("score.lambda", "-0.5", "must be a finite number >= 0, not -0.5");
  ExpectRefused("score.diff_bandwidth", "0", "must be a finite number > 0, not 0");
  ExpectRefused("candidates.max_rotation_deg", "181", "must be a finite number in [0, 180]");
  ExpectRefused("finetune.budgets", "[1e400]", "must be a non-empty list of numbers");
  EXPECT_NE(FlagError("finetune.budgets", "0.5,nan").find("each in (0, 100]"), std::string::npos);
  EXPECT_NE(FileError("finetune.budgets", "[]").find("finetune.budgets"), std::string::npos);
  EXPECT_DOUBLE_EQ(FromFile("score.gs_offset", "-0.25").observability.offset, -0.25);
  EXPECT_DOUBLE_EQ(FromFile("score.lambda", "3").score.lambda, 3.0);  // an integer is a number
}

// The regressor's sections are read with their ranges too, whether or not
// their stages run.
TEST_F(RunConfigRangeTest, RegressorSectionsAreCheckedWhenRead) {
  ExpectRefused("model.refine_frames", "1001", "must be an integer in [0, 1000], not 1001");
  ExpectRefused("model.coordinate_width", "4", "must be an integer in [8, 2147483647], not 4");
  ExpectRefused("finetune.epochs", "2.5", "must be an integer in [1, 2147483647], not 2.5");
  ExpectRefused("model.input_width", "5000", "must be an integer in [16, 4096], not 5000");
}

// A number too large for a double elsewhere in the file is named by its key.
TEST_F(RunConfigRangeTest, OverflowOutsideAFieldNamesWhereItIs) {
  WriteFileAtomic(file_, R"({"train": "t", "candidates": 1e400})");
  try {
    ReadRunConfigJson(file_);
    FAIL() << "accepted 1e400";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find(file_.string() + ": candidates: 1e400"),
              std::string::npos)
        << error.what();
  }
  WriteFileAtomic(file_, R"({"train": "t", "score": {"knn": 3}})");
  EXPECT_EQ(ParseRunConfig(ReadRunConfigJson(file_), "run.json").score.knn, 3u);
}

// RunConfig::Check() applies the same rules to a config built in code.
TEST(RunConfigCheck, AppliesTheTableRulesToAConfigBuiltInCode) {
  RunConfig config;
  config.train = "t";
  config.select.k = -1;
  try {
    config.Check();
    FAIL() << "accepted select.k -1";
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "select.k must be an integer in [0, 2147483647], not -1");
  }
  config.select.k = 0;
  config.observability.offset = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(config.Check(), InputError);
}

// What --help shows of each field comes from the same rules.
TEST(RunConfigTypes, EveryFieldShowsItsTypeAndRange) {
  const auto type = [](const char* key) { return RunConfigField(key).value_type; };
  EXPECT_EQ(type("select.k"), "INT >= 0");
  EXPECT_EQ(type("candidates.pool_size"), "INT >= 0");
  EXPECT_EQ(type("model.refine_frames"), "INT in [0, 1000]");
  EXPECT_EQ(type("reconstruct.sh_degree"), "INT in [0, 3]");
  EXPECT_EQ(type("seed"), "INT >= 0");
  EXPECT_EQ(type("score.knn"), "INT >= 1");
  EXPECT_EQ(type("score.lambda"), "FLOAT >= 0");
  EXPECT_EQ(type("score.diff_bandwidth"), "FLOAT > 0");
  EXPECT_EQ(type("score.gs_offset"), "FLOAT");
  EXPECT_EQ(type("candidates.max_rotation_deg"), "FLOAT in [0, 180]");
  EXPECT_EQ(type("finetune.real_fractions"), "FLOAT,... each in (0, 1]");
  EXPECT_EQ(type("report"), "BOOL");
  EXPECT_EQ(type("train"), "PATH");
  EXPECT_EQ(type("model.coordinates"), "{network,patch-index}");
  EXPECT_EQ(type("model.regressor"), "{image,map-relative}");
  EXPECT_EQ(type("reconstruct.init"), "{auto,points,depth,random}");
  EXPECT_EQ(type("eval.predictions"), "LABEL=PATH,...");
  for (const ConfigField& field : RunConfigFields()) {
    EXPECT_FALSE(field.value_type.empty()) << field.key;
    EXPECT_TRUE(field.check) << field.key;
    EXPECT_NE(field.value_type, "TEXT") << field.key;
  }
}

}  // namespace
}  // namespace posecompass
