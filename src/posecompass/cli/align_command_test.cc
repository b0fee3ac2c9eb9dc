// posecompass align on the toy room: each method writes a render folder, and
// missing inputs are one error line.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>

#include "posecompass/cli/cli_test_fixture.h"
#include "posecompass/io/dataset.h"
#include "posecompass/regressor/common/toy_scene.h"
#include "posecompass/util/files.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

class AlignCommandTest : public CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    ToySceneOptions real;
    real.frames = 40;
    real.gain[0] = 1.2;
    real.gain[2] = 0.8;
    WriteToyDataset(dir_ / "real", real);
    ToySceneOptions plain;
    plain.frames = 40;
    WriteToyDataset(dir_ / "plain", plain);  // plain/test stands for the renders
  }
};

TEST_F(AlignCommandTest, EachClassicalMethodWritesARenderFolder) {
  for (const char* method : {"none", "reinhard", "histogram"}) {
    const std::string out = Path(std::string("out_") + method);
    ASSERT_EQ(Run({"align",
                   "--renders",
                   Path("plain/test"),
                   "--real",
                   Path("real/train"),
                   "--method",
                   method,
                   "--out",
                   out}),
              0)
        << stderr_;
    EXPECT_EQ(ReadDataset(out).frames.size(), 10u) << method;
    EXPECT_TRUE(fs::exists(fs::path(out) / "alignment.json")) << method;
  }
}

TEST_F(AlignCommandTest, MissingInputsAreOneErrorLine) {
  const std::vector<std::vector<std::string>> cases = {
      {"--method", "model"},
      {"--method", "learned"},
      {"--method", "model", "--model", Path("real/train/poses.csv")},
  };
  for (const auto& extra : cases) {
    std::vector<std::string> args = {"align",
                                     "--renders",
                                     Path("plain/test"),
                                     "--real",
                                     Path("real/train"),
                                     "--out",
                                     Path("out")};
    args.insert(args.end(), extra.begin(), extra.end());
    EXPECT_EQ(Run(args), 1) << fmt::format("{}", fmt::join(extra, " "));
    EXPECT_EQ(std::count(stderr_.begin(), stderr_.end(), '\n'), 1) << stderr_;
  }
  EXPECT_EQ(Run({"align",
                 "--renders",
                 Path("plain/test"),
                 "--real",
                 Path("real/train"),
                 "--method",
                 "difix",
                 "--out",
                 Path("out")}),
            2);
}

}  // namespace
}  // namespace posecompass
