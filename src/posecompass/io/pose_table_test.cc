#include "posecompass/io/pose_table.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

class PoseTableTest : public ::testing::Test {
 protected:
  fs::path Write(const std::string& name, const std::string& text) {
    const fs::path path = dir_ / name;
    WriteFileAtomic(path, text);
    return path;
  }
  std::string ErrorOf(const fs::path& path) {
    try {
      ReadPoseTable(path);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  TempFolder temp_{"pose_table"};
  fs::path dir_ = temp_.path();
};

TEST_F(PoseTableTest, RoundTripIsExact) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal;
  PoseTable table;
  table.extra_columns = {"source", "score"};
  for (int i = 0; i < 500; ++i) {
    Pose pose;
    pose.rotation =
        Eigen::Quaterniond(normal(rng), normal(rng), normal(rng), normal(rng)).normalized();
    pose.translation = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)) * 10.0;
    table.Add("frame-" + std::to_string(i), pose, {"src", std::to_string(i)});
  }
  const fs::path path = dir_ / "poses.csv";
  WritePoseTable(path, table);
  const PoseTable back = ReadPoseTable(path);
  ASSERT_EQ(back.size(), table.size());
  EXPECT_EQ(back.extra_columns, table.extra_columns);
  for (size_t i = 0; i < table.size(); ++i) {
    EXPECT_EQ(back.names[i], table.names[i]);
    EXPECT_EQ(back.poses[i].translation, table.poses[i].translation);
    const Eigen::Quaterniond q = CanonicalQuaternion(table.poses[i].rotation);
    EXPECT_EQ(back.poses[i].rotation.coeffs(), q.coeffs()) << i;
    EXPECT_GE(back.poses[i].rotation.w(), 0.0);
    EXPECT_EQ(back.extras[i], table.extras[i]);
  }
  // Writing what was read gives the same bytes.
  EXPECT_EQ(FormatPoseTable(back), ReadTextFile(path));
}

TEST_F(PoseTableTest, RenormalisesSmallErrors) {
  const auto path = Write("a.csv", "name,tx,ty,tz,qw,qx,qy,qz\na,1,2,3,1.0004,0,0,0\n");
  const PoseTable table = ReadPoseTable(path);
  EXPECT_DOUBLE_EQ(table.poses[0].rotation.norm(), 1.0);
}

TEST_F(PoseTableTest, BadInputNamesFileLineAndColumn) {
  const std::string header = "name,tx,ty,tz,qw,qx,qy,qz\n";
  EXPECT_NE(ErrorOf(Write("h.csv", "name,x,y,z\n")).find("h.csv:1"), std::string::npos);
  EXPECT_NE(ErrorOf(Write("few.csv", header + "a,1,2,3,1,0,0\n")).find("few.csv:2"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Write("nan.csv", header + "a,1,2,3,1,0,0,0\nb,nan,2,3,1,0,0,0\n"))
                .find("nan.csv:3 column tx"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Write("txt.csv", header + "a,1,2,x3,1,0,0,0\n")).find("column tz"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Write("q.csv", header + "a,1,2,3,1.1,0,0,0\n")).find("norm"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Write("qnan.csv", header + "a,1,2,3,nan,0,0,0\n")).find("qnan.csv:2"),
            std::string::npos);
  EXPECT_NE(ErrorOf(dir_ / "missing.csv").find("missing.csv: no such file"), std::string::npos);
  EXPECT_NE(ErrorOf(Write("empty.csv", "")).find("empty.csv"), std::string::npos);
}

}  // namespace
}  // namespace posecompass
