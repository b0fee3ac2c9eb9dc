// `posecompass reconstruct` on frames rendered from a small generated splat:
// a run and its --eval, the bad input it refuses (one line each, nothing
// written), and a run killed with SIGKILL that resumes from its checkpoint
// and writes the same bytes as an uninterrupted one.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include "posecompass/cli/cli_test_fixture.h"
#include "posecompass/image/image_io.h"
#include "posecompass/image/resize.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/util/files.h"

extern char** environ;

namespace posecompass {
namespace {

namespace fs = std::filesystem;

// 300 coloured Gaussians on a wall z = 3 in front of the cameras.
GaussianScene Wall() {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  GaussianScene scene;
  scene.sh_degree = 0;
  const int n = 300;
  scene.Resize(n);
  for (int i = 0; i < n; ++i) {
    scene.positions[3 * i + 0] = 2.4f * unit(rng) - 1.2f;
    scene.positions[3 * i + 1] = 1.8f * unit(rng) - 0.9f;
    scene.positions[3 * i + 2] = 3.0f + 0.2f * unit(rng);
    for (int a = 0; a < 3; ++a) scene.log_scales[3 * i + a] = std::log(0.06f + 0.06f * unit(rng));
    scene.rotations[4 * i + 0] = 1.0f;
    scene.opacity_logits[i] = 3.0f;
    for (int c = 0; c < 3; ++c) scene.sh[3 * i + c] = 1.5f * unit(rng) - 0.75f;
  }
  return scene;
}

class ReconstructCommandTest : public CliTest {
 protected:
  void SetUp() override {
    WritePly(Path("wall.ply"), Wall());
    PoseTable poses;
    for (int i = 0; i < 8; ++i) {
      Pose pose;
      pose.translation = Eigen::Vector3d(0.08 * (i % 4) - 0.12, 0.05 * (i / 4), 0.0);
      poses.Add(fmt::format("frame-{}.png", i), pose);
    }
    WritePoseTable(Path("poses.csv"), poses);
    WriteFileAtomic(Path("camera.json"),
                    R"({"width": 48, "height": 36, "fx": 45, "fy": 45, "cx": 24, "cy": 18})");
    ASSERT_EQ(Run({"render",
                   "--splat",
                   Path("wall.ply"),
                   "--poses",
                   Path("poses.csv"),
                   "--camera",
                   Path("camera.json"),
                   "--out",
                   Path("frames")}),
              0)
        << stderr_;
  }

  std::vector<std::string> Base(const std::string& data,
                                const std::string& out,
                                int iterations = 60) const {
    return {"reconstruct",
            "--data",
            data,
            "--out",
            Path(out),
            "--width",
            "0",
            "--iterations",
            std::to_string(iterations),
            "--random-points",
            "300",
            "--max-gaussians",
            "1500",
            "--threads",
            "2"};
  }
};

TEST_F(ReconstructCommandTest, TrainsASplatFromTheFrames) {
  std::vector<std::string> args = Base(Path("frames"), "rec.ply");
  args.insert(args.end(), {"--init", "random"});
  ASSERT_EQ(Run(args), 0) << stderr_;
  const GaussianScene scene = ReadScene(Path("rec.ply"));
  EXPECT_GT(scene.size(), 0u);
  // Checkpoints are removed once the run is done.
  EXPECT_FALSE(fs::exists(Path("rec.ply.checkpoint")));
}

TEST_F(ReconstructCommandTest, FramesWithoutImagesAreRefused) {
  // The pose table alone: its frame names point at no image.
  ExpectError({"reconstruct",
               "--data",
               Path("poses.csv"),
               "--camera",
               Path("camera.json"),
               "--out",
               Path("rec.ply"),
               "--init",
               "random"},
              "frame 'frame-0.png' has no image");
  EXPECT_FALSE(fs::exists(Path("rec.ply")));
}

TEST_F(ReconstructCommandTest, ImagesOfMixedSizesAreRefused) {
  // Same aspect, half the size: one camera cannot hold both.
  const Image image = ReadPng(Path("frames/frame-3.png"));
  WritePng(Path("frames/frame-3.png"), ResizeArea(image, 24, 18));
  std::vector<std::string> args = Base(Path("frames"), "rec.ply");
  args.insert(args.end(), {"--init", "random"});
  ExpectError(args, "frame-3.png: the image is 24x18, the first frame's");
  EXPECT_FALSE(fs::exists(Path("rec.ply")));
}

// No COLMAP points and no depth: auto starts from random points in the
// training frusta, saying so in one warning; --init points stays strict.
TEST_F(ReconstructCommandTest, AutoInitialisationWithNothingToStartFromStartsAtRandom) {
  std::vector<std::string> points = Base(Path("frames"), "rec.ply");
  points.insert(points.end(), {"--init", "points"});
  ExpectError(points, "--init points needs COLMAP's points3D.txt");
  EXPECT_FALSE(fs::exists(Path("rec.ply")));
  ASSERT_EQ(Run(Base(Path("frames"), "rec.ply", 20)), 0) << stderr_;
  EXPECT_NE(stderr_.find("no COLMAP points3D.txt or points3D.bin and no depth images; starting "
                         "from 300 random points in the training frusta (--init random)"),
            std::string::npos)
      << stderr_;
  EXPECT_EQ(std::count(stderr_.begin(), stderr_.end(), '\n'), 1) << stderr_;
  EXPECT_TRUE(fs::exists(Path("rec.ply")));
}

TEST_F(ReconstructCommandTest, UnsupportedCameraModelsAreRefused) {
  fs::create_directories(Path("colmap/images"));
  for (int i = 0; i < 2; ++i) {
    fs::copy_file(Path(fmt::format("frames/frame-{}.png", i)),
                  Path(fmt::format("colmap/images/frame-{}.png", i)));
  }
  const std::string images =
      "1 1 0 0 0 0 0 0 1 frame-0.png\n\n2 1 0 0 0 -0.08 0 0 1 frame-1.png\n\n";
  WriteFileAtomic(Path("colmap/images.txt"), images);
  // A model no reader knows.
  WriteFileAtomic(Path("colmap/cameras.txt"), "1 FOV 48 36 45 45 24 18 0.1\n");
  std::vector<std::string> args = Base(Path("colmap"), "rec.ply");
  args.insert(args.end(), {"--init", "random"});
  ExpectError(args, "unsupported COLMAP camera model 'FOV'");
  // A fisheye model: read as pinhole elsewhere (with a warning), refused here.
  WriteFileAtomic(Path("colmap/cameras.txt"), "1 OPENCV_FISHEYE 48 36 45 45 24 18 0.1 0 0 0\n");
  ExpectError(args, "camera model OPENCV_FISHEYE has a distortion that is not undone on load");
  EXPECT_FALSE(fs::exists(Path("rec.ply")));
}

// The binary, started as its own process so that it can be killed.
pid_t Spawn(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return -1;
  return pid;
}

TEST_F(ReconstructCommandTest, AKilledRunResumesFromItsCheckpointToTheSameBytes) {
  const std::string binary = POSECOMPASS_BINARY;
  if (!fs::exists(binary)) GTEST_SKIP() << "no posecompass binary at " << binary;
  // Long enough to be killed part way; a checkpoint every 20 iterations.
  const auto with_out = [&](const std::string& out) {
    std::vector<std::string> args = Base(Path("frames"), out, 300);
    args.insert(args.end(), {"--init", "random", "--checkpoint-every", "20"});
    return args;
  };

  ASSERT_EQ(Run(with_out("whole.ply")), 0) << stderr_;

  std::vector<std::string> spawned = {binary, "--log-level", "warn"};
  for (const std::string& a : with_out("resumed.ply")) spawned.push_back(a);
  const pid_t pid = Spawn(spawned);
  ASSERT_GT(pid, 0);
  const fs::path checkpoint = Path("resumed.ply.checkpoint");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (!fs::exists(checkpoint) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the run ended before it was killed; status " << status;
  ASSERT_TRUE(fs::exists(checkpoint));
  EXPECT_FALSE(fs::exists(Path("resumed.ply")));

  ASSERT_EQ(Run(with_out("resumed.ply")), 0) << stderr_;
  EXPECT_EQ(ReadTextFile(Path("resumed.ply")), ReadTextFile(Path("whole.ply")));
  EXPECT_FALSE(fs::exists(checkpoint));
}

}  // namespace
}  // namespace posecompass
