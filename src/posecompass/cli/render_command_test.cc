// `posecompass render` run in-process on a tiny scene written with WritePly.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "posecompass/cli/command_registry.h"
#include "posecompass/image/image_io.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

// A few coloured Gaussians on a plane z = 3 in front of the identity camera.
GaussianScene TinyScene() {
  GaussianScene scene;
  scene.sh_degree = 1;
  const int n = 12;
  scene.Resize(n);
  for (int i = 0; i < n; ++i) {
    scene.positions[3 * i + 0] = 0.25f * static_cast<float>(i % 4) - 0.4f;
    scene.positions[3 * i + 1] = 0.3f * static_cast<float>(i / 4) - 0.3f;
    scene.positions[3 * i + 2] = 3.0f;
    for (int a = 0; a < 3; ++a) scene.log_scales[3 * i + a] = std::log(0.15f);
    scene.rotations[4 * i + 0] = 1.0f;
    scene.rotations[4 * i + 1] = scene.rotations[4 * i + 2] = scene.rotations[4 * i + 3] = 0.0f;
    scene.opacity_logits[i] = 2.0f;
    for (int c = 0; c < 3; ++c) {
      for (int k = 0; k < 4; ++k) {
        scene.sh[(i * 3 + c) * 4 + k] = k == 0 ? 0.3f * static_cast<float>((i + c) % 3) : 0.1f;
      }
    }
  }
  return scene;
}

class RenderCommandTest : public ::testing::Test {
 protected:
  void SetUp() override {
    WritePly(Path("scene.ply"), TinyScene());
    PoseTable poses;
    for (int i = 0; i < 5; ++i) {
      Pose pose;
      pose.translation = Eigen::Vector3d(0.05 * i, -0.03 * i, 0.0);
      poses.Add(i == 4 ? "sub/dir/frame-4.png" : fmt::format("frame-{}", i), pose);
    }
    WritePoseTable(Path("poses.csv"), poses);
    WriteFileAtomic(Path("camera.json"),
                    R"({"width": 64, "height": 48, "fx": 60, "fy": 60, "cx": 32, "cy": 24})");
  }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  int Run(std::vector<std::string> args) {
    args.insert(args.begin(), {"posecompass", "--log-level", "warn", "render"});
    ::testing::internal::CaptureStderr();
    const int code = RunCli(args);
    stderr_ = ::testing::internal::GetCapturedStderr();
    return code;
  }
  std::vector<std::string> Base(const std::string& out) const {
    return {"--splat",
            Path("scene.ply"),
            "--poses",
            Path("poses.csv"),
            "--camera",
            Path("camera.json"),
            "--out",
            Path(out)};
  }
  void ExpectError(std::vector<std::string> extra, const std::string& expected) {
    std::vector<std::string> args = Base("bad");
    args.insert(args.end(), extra.begin(), extra.end());
    EXPECT_NE(Run(args), 0) << fmt::format("{}", fmt::join(args, " "));
    EXPECT_NE(stderr_.find(expected), std::string::npos) << stderr_;
    EXPECT_EQ(std::count(stderr_.begin(), stderr_.end(), '\n'), 1) << stderr_;
  }

  TempFolder temp_{"render_command"};
  fs::path dir_ = temp_.path();
  std::string stderr_;
};

TEST_F(RenderCommandTest, WritesImagesArraysAndADataset) {
  std::vector<std::string> args = Base("out");
  args.insert(args.end(),
              {"--npy", "--width", "32", "--timing", Path("timing.json"), "--background", "0,0,1"});
  ASSERT_EQ(Run(args), 0) << stderr_;
  const Image image = ReadPng(Path("out/frame-0.png"));
  EXPECT_EQ(image.width, 32);
  EXPECT_EQ(image.height, 24);
  EXPECT_EQ(image.channels, 3);
  // The blue background shows in a corner, the splat in the middle.
  EXPECT_NEAR(image.at(0, 0, 2), 1.0f, 1e-6);
  EXPECT_LT(image.at(16, 12, 2), 0.9f);
  EXPECT_TRUE(fs::exists(Path("out/sub/dir/frame-4.png")));
  for (const char* suffix : {".rgb.npy", ".alpha.npy", ".depth.npy"}) {
    EXPECT_TRUE(fs::exists(Path(std::string("out/frame-1") + suffix))) << suffix;
  }
  // An [H, W] float32 array: header then 32 * 24 * 4 bytes.
  EXPECT_GT(fs::file_size(Path("out/frame-1.depth.npy")), 32u * 24u * 4u);
  EXPECT_LT(fs::file_size(Path("out/frame-1.depth.npy")), 32u * 24u * 4u + 200u);

  // The folder is a dataset: names, poses, image paths and the camera.
  const Dataset rendered = ReadDataset(Path("out"));
  ASSERT_EQ(rendered.frames.size(), 5u);
  EXPECT_EQ(rendered.frames[4].name, "sub/dir/frame-4.png");
  EXPECT_EQ(rendered.frames[4].image_path, fs::path(Path("out")) / "sub/dir/frame-4.png");
  EXPECT_NEAR(rendered.frames[2].world_from_cam.translation.x(), 0.1, 1e-12);
  ASSERT_TRUE(rendered.intrinsics.has_value());
  EXPECT_EQ(rendered.intrinsics->width, 32);

  std::ifstream timing_file(Path("timing.json"));
  const nlohmann::json timing = nlohmann::json::parse(timing_file);
  EXPECT_EQ(timing["summary"]["frames"], 5);
  EXPECT_EQ(timing["frames"].size(), 5u);
  EXPECT_GT(timing["frames"][0]["blends"].get<double>(), 0.0);
  EXPECT_EQ(timing["frames"][4]["name"], "sub/dir/frame-4.png");
}

TEST_F(RenderCommandTest, ShardsSplitTheRowsAndNoImagesWritesNone) {
  for (const char* shard : {"1/2", "2/2"}) {
    std::vector<std::string> args = Base("sharded");
    args.insert(args.end(), {"--shard", shard, "--scale", "0.5", "--threads", "1"});
    ASSERT_EQ(Run(args), 0) << stderr_;
  }
  const PoseTable first = ReadPoseTable(Path("sharded/poses.shard-1-of-2.csv"));
  const PoseTable second = ReadPoseTable(Path("sharded/poses.shard-2-of-2.csv"));
  ASSERT_EQ(first.size(), 2u);  // rows [0, 2) and [2, 5)
  ASSERT_EQ(second.size(), 3u);
  EXPECT_EQ(first.names[1], "frame-1");
  EXPECT_EQ(second.names[0], "frame-2");
  EXPECT_TRUE(fs::exists(Path("sharded/frame-3.png")));

  std::vector<std::string> args = Base("blind");
  args.push_back("--no-images");
  ASSERT_EQ(Run(args), 0) << stderr_;
  EXPECT_FALSE(fs::exists(Path("blind/frame-0.png")));
  EXPECT_EQ(ReadPoseTable(Path("blind/poses.csv")).size(), 5u);
}

TEST_F(RenderCommandTest, SameImagesForAnyThreadCount) {
  for (const char* threads : {"1", "2"}) {
    std::vector<std::string> args = Base(std::string("threads") + threads);
    args.insert(args.end(), {"--threads", threads, "--npy"});
    ASSERT_EQ(Run(args), 0) << stderr_;
  }
  for (const char* file : {"frame-2.png", "frame-2.rgb.npy", "frame-2.depth.npy"}) {
    EXPECT_EQ(ReadTextFile(Path(std::string("threads1/") + file)),
              ReadTextFile(Path(std::string("threads2/") + file)))
        << file;
  }
}

TEST_F(RenderCommandTest, SplatFromWorldPlacesThePosesInTheSplatFrame) {
  // The same scene in a splat frame twice as large and shifted: p_splat = 2 p + t.
  GaussianScene splat = TinyScene();
  for (size_t i = 0; i < splat.size(); ++i) {
    splat.positions[3 * i + 0] = 2.0f * splat.positions[3 * i + 0] + 1.0f;
    splat.positions[3 * i + 1] = 2.0f * splat.positions[3 * i + 1] - 0.5f;
    splat.positions[3 * i + 2] = 2.0f * splat.positions[3 * i + 2];
    for (int a = 0; a < 3; ++a) splat.log_scales[3 * i + a] += std::log(2.0f);
  }
  WritePly(Path("splat.ply"), splat);
  WriteFileAtomic(Path("splat_from_world.txt"), "2 0 0 1\n0 2 0 -0.5\n0 0 2 0\n0 0 0 1\n");
  std::vector<std::string> world_args = Base("world");
  world_args.push_back("--npy");
  ASSERT_EQ(Run(world_args), 0) << stderr_;
  ASSERT_EQ(Run({"--splat",
                 Path("splat.ply"),
                 "--splat-from-world",
                 Path("splat_from_world.txt"),
                 "--poses",
                 Path("poses.csv"),
                 "--camera",
                 Path("camera.json"),
                 "--out",
                 Path("aligned"),
                 "--npy"}),
            0)
      << stderr_;
  const Image world = ReadPng(Path("world/frame-3.png"));
  const Image aligned = ReadPng(Path("aligned/frame-3.png"));
  ASSERT_EQ(world.data.size(), aligned.data.size());
  double worst = 0.0;
  for (size_t i = 0; i < world.data.size(); ++i) {
    worst = std::max(worst, static_cast<double>(std::abs(world.data[i] - aligned.data[i])));
  }
  EXPECT_LE(worst, 1.5 / 255.0);
  // Depth comes back in dataset units: the npy files agree.
  const std::string a = ReadTextFile(Path("world/frame-3.depth.npy"));
  const std::string b = ReadTextFile(Path("aligned/frame-3.depth.npy"));
  ASSERT_EQ(a.size(), b.size());
  const size_t header = a.size() - 64 * 48 * sizeof(float);
  double depth_error = 0.0;
  for (size_t i = header; i + sizeof(float) <= a.size(); i += sizeof(float)) {
    float da, db;
    std::memcpy(&da, a.data() + i, sizeof(float));
    std::memcpy(&db, b.data() + i, sizeof(float));
    depth_error = std::max(depth_error, static_cast<double>(std::abs(da - db)));
  }
  EXPECT_LT(depth_error, 1e-3);
}

TEST_F(RenderCommandTest, BadInputIsOneClearLine) {
  ExpectError({"--background", "1,2"}, "--background");
  ExpectError({"--background", "1,x,2"}, "--background");
  ExpectError({"--scale", "0.5", "--width", "20"}, "exclude each other");
  ExpectError({"--height", "20"}, "--height needs --width");
  ExpectError({"--shard", "3/2"}, "--shard");
  ExpectError({"--timing", Path("missing/dir/t.json")}, "--timing");

  std::vector<std::string> args = Base("bad");
  args[1] = Path("missing.ply");
  EXPECT_NE(Run(args), 0);
  EXPECT_NE(stderr_.find("missing.ply"), std::string::npos) << stderr_;

  // A pose CSV without a camera.json beside it carries no intrinsics: without
  // --camera it is an error.
  fs::create_directories(dir_ / "nocam");
  fs::copy_file(Path("poses.csv"), Path("nocam/poses.csv"));
  args = {"--splat", Path("scene.ply"), "--poses", Path("nocam/poses.csv"), "--out", Path("bad")};
  EXPECT_NE(Run(args), 0);
  EXPECT_NE(stderr_.find("--camera"), std::string::npos) << stderr_;

  PoseTable escaping;
  escaping.Add("../outside", Pose::Identity());
  WritePoseTable(Path("escaping.csv"), escaping);
  args = Base("bad");
  args[3] = Path("escaping.csv");
  EXPECT_NE(Run(args), 0);
  EXPECT_NE(stderr_.find("leaves the output folder"), std::string::npos) << stderr_;
}

}  // namespace
}  // namespace posecompass
