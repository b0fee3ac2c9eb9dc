// The layering check on the real tree (every #include between modules is in
// the CMake DEPS) and on a fixture tree that it must accept or reject.
#include "layering_check.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

const fs::path kTestdata = POSECOMPASS_LAYERING_TESTDATA;

LayeringTarget* Find(std::vector<LayeringTarget>& targets, const std::string& name) {
  for (LayeringTarget& target : targets) {
    if (target.name == name) return &target;
  }
  ADD_FAILURE() << "no target " << name;
  return &targets.front();
}

TEST(Layering, RealTreeIncludesOnlyWhatCMakeDeclares) {
  const std::vector<LayeringTarget> targets = ReadLayeringTargets(POSECOMPASS_LAYERING_JSON);
  const LayeringReport report = CheckLayering(POSECOMPASS_SOURCE_DIR, targets);
  EXPECT_TRUE(report.ok()) << "fix the DEPS in the CMakeLists.txt (or the #include):\n"
                           << report.Problems();
  // Not vacuous: every module, test and benchmark was seen.
  EXPECT_GT(targets.size(), 30u);
  EXPECT_GT(report.files, 150u);
  EXPECT_GT(report.edges, 200u);
}

TEST(Layering, CleanFixtureIsAccepted) {
  const LayeringReport report =
      CheckLayering(kTestdata / "tree", ReadLayeringTargets(kTestdata / "clean_targets.json"));
  EXPECT_TRUE(report.ok()) << report.Problems();
  EXPECT_EQ(report.files, 7u);
  // high.h, high_test.cc and high_bench.cc reach another module.
  EXPECT_EQ(report.edges, 3u);
}

TEST(Layering, UndeclaredEdgeIsRejected) {
  const LayeringReport report =
      CheckLayering(kTestdata / "tree", ReadLayeringTargets(kTestdata / "undeclared_targets.json"));
  EXPECT_FALSE(report.ok());
  EXPECT_EQ(report.undeclared,
            std::vector<std::string>{"high/high.h -> low (not in the DEPS of posecompass_high)"});
  EXPECT_TRUE(report.unused.empty()) << report.Problems();
  EXPECT_TRUE(report.cycles.empty()) << report.Problems();
}

TEST(Layering, TestFilesAreCheckedAgainstTheirTestTarget) {
  std::vector<LayeringTarget> targets = ReadLayeringTargets(kTestdata / "clean_targets.json");
  Find(targets, "high_test")->deps = {"high"};
  const LayeringReport report = CheckLayering(kTestdata / "tree", targets);
  EXPECT_EQ(report.undeclared,
            std::vector<std::string>{"high/high_test.cc -> low (not in the DEPS of high_test)"});
}

TEST(Layering, UnusedDepsAndCyclesAreRejected) {
  std::vector<LayeringTarget> targets = ReadLayeringTargets(kTestdata / "clean_targets.json");
  Find(targets, "posecompass_low")->deps = {"high"};
  const LayeringReport report = CheckLayering(kTestdata / "tree", targets);
  EXPECT_TRUE(report.undeclared.empty()) << report.Problems();
  EXPECT_EQ(report.unused,
            std::vector<std::string>{
                "posecompass_low: DEPS name high but none of its files includes it"});
  EXPECT_EQ(report.cycles, std::vector<std::string>{"high -> low -> high"});
}

TEST(Layering, NestedFolderIsAModuleOfItsOwn) {
  const LayeringReport report = CheckLayering(
      kTestdata / "nested_tree", ReadLayeringTargets(kTestdata / "nested_targets.json"));
  EXPECT_TRUE(report.ok()) << report.Problems();
  EXPECT_EQ(report.files, 4u);
  // top.h reaches top_part.
  EXPECT_EQ(report.edges, 1u);
}

TEST(Layering, EdgeUpToAnEnclosingFolderIsRejected) {
  std::vector<LayeringTarget> targets = ReadLayeringTargets(kTestdata / "nested_targets.json");
  LayeringTarget* part = Find(targets, "posecompass_top_part");
  part->sources.push_back("src/posecompass/top/part/part_up.cc");
  const LayeringReport undeclared = CheckLayering(kTestdata / "nested_tree", targets);
  EXPECT_EQ(undeclared.undeclared,
            std::vector<std::string>{
                "top_part/part_up.cc -> top (not in the DEPS of posecompass_top_part)"});
  const std::vector<std::string> upward{
      "top_part/part_up.cc -> top (top's folder encloses this one; edges run down only)"};
  EXPECT_EQ(undeclared.upward, upward);
  part->deps = {"top"};
  const LayeringReport declared = CheckLayering(kTestdata / "nested_tree", targets);
  EXPECT_TRUE(declared.undeclared.empty()) << declared.Problems();
  EXPECT_EQ(declared.upward, upward);
  EXPECT_EQ(declared.cycles, std::vector<std::string>{"top -> top_part -> top"});
}

TEST(Layering, IncludedModulesReadsIncludeLinesOnly) {
  const std::string text =
      "#include \"posecompass/geometry/pose.h\"\n"
      "  #  include <posecompass/util/error.h>\n"
      "// #include \"posecompass/render/renderer.h\"\n"
      "#include \"other/posecompass/scene/x.h\"\n"
      "#include <vector>\n"
      "#include \"posecompass/top.h\"\n"
      "#include \"posecompass/regressor/common/image_cache.h\"\n"
      "const char* s = \"#include posecompass/io/dataset.h\";\n";
  EXPECT_EQ(IncludedModules(text), (std::set<std::string>{"geometry", "regressor_common", "util"}));
}

TEST(Layering, BadTargetFilesAreInputErrors) {
  EXPECT_THROW(ReadLayeringTargets(kTestdata / "missing.json"), InputError);
  EXPECT_THROW(ReadLayeringTargets(kTestdata / "tree" / "bench" / "high_bench.cc"), InputError);
  EXPECT_THROW(ParseTargetKind("shared"), InputError);
}

}  // namespace
}  // namespace posecompass
