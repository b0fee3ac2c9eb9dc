// The commands on a capture without a split of its own (a transforms.json of
// posed images, no points, no depth): --test-every, the same results from
// any working folder, reconstruct's auto initialisation, and the bad input
// they refuse (one line each, nothing written).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "posecompass/cli/cli_test_fixture.h"
#include "posecompass/image/image_io.h"
#include "posecompass/io/colmap_test_util.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

constexpr int kFrames = 8;

// A smooth pattern that differs from frame to frame.
Image FramePattern(int width, int height, int frame) {
  Image image(width, height, 3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      for (int c = 0; c < 3; ++c) {
        image.at(x, y, c) = static_cast<float>(0.5 + 0.4 * std::sin(0.2 * x + c + frame) *
                                                         std::cos(0.15 * y - 0.3 * frame));
      }
    }
  }
  return image;
}

size_t Rows(const std::string& csv) {
  const std::string text = ReadTextFile(csv);
  return static_cast<size_t>(std::count(text.begin(), text.end(), '\n')) - 1;  // less the header
}

class CaptureCommandTest : public CliTest {
 protected:
  // capture/: transforms.json with kFrames posed 48x36 images in images/,
  // cameras looking along OpenGL -z (OpenCV +z) side by side.
  void SetUp() override {
    std::string frames;
    for (int i = 0; i < kFrames; ++i) {
      frames += fmt::format(R"({}{{"file_path": "images/frame-{}.png", "transform_matrix":
          [[1,0,0,{}],[0,-1,0,{}],[0,0,-1,0],[0,0,0,1]]}})",
                            i == 0 ? "" : ",",
                            i,
                            0.08 * (i % 4) - 0.12,
                            0.05 * (i / 4));
      WriteFrame(i, 48, 36);
    }
    WriteFileAtomic(
        Path("capture/transforms.json"),
        R"({"w": 48, "h": 36, "fl_x": 45, "fl_y": 45, "cx": 24, "cy": 18, "frames": [)" + frames +
            "]}");
  }
  void WriteFrame(int i, int width, int height) {
    CreateDirectories(Path("capture/images"));
    WritePng(Path(fmt::format("capture/images/frame-{}.png", i)), FramePattern(width, height, i));
  }
  std::vector<std::string> Reconstruct(const std::string& data, const std::string& out) const {
    return {"reconstruct",
            "--data",
            data,
            "--out",
            Path(out),
            "--width",
            "0",
            "--iterations",
            "20",
            "--random-points",
            "200",
            "--max-gaussians",
            "500",
            "--threads",
            "1"};
  }
};

// From other working folders, the capture as relative paths (with "..", a
// plain name, "./" and a trailing separator) and as an absolute path: the
// same candidates and the same reconstruction, byte for byte.
TEST_F(CaptureCommandTest, RelativeAndAbsolutePathsFromAnotherFolderGiveTheSameResults) {
  CreateDirectories(Path("elsewhere"));
  const std::vector<std::pair<std::string, std::string>> reads = {
      {Path("elsewhere"), "../capture"},
      {dir_.string(), "capture"},
      {dir_.string(), "./capture/"},
      {Path("elsewhere"), Path("capture")}};
  for (size_t i = 0; i < reads.size(); ++i) {
    WorkingFolder here(reads[i].first);
    const std::string& data = reads[i].second;
    ASSERT_EQ(Run({"candidates",
                   "--train",
                   data,
                   "--per-pose",
                   "5",
                   "--out",
                   Path(fmt::format("candidates{}.csv", i))}),
              0)
        << data << ": " << stderr_;
    // No points and no depth: auto starts from random points, with one warning.
    ASSERT_EQ(Run(Reconstruct(data, fmt::format("rec{}.ply", i))), 0) << data << ": " << stderr_;
    EXPECT_NE(stderr_.find("no COLMAP points3D.txt or points3D.bin and no depth images; starting "
                           "from 200 random points in the training frusta (--init random)"),
              std::string::npos)
        << stderr_;
    EXPECT_EQ(std::count(stderr_.begin(), stderr_.end(), '\n'), 1) << stderr_;
  }
  for (size_t i = 1; i < reads.size(); ++i) {
    EXPECT_EQ(ReadTextFile(Path(fmt::format("candidates{}.csv", i))),
              ReadTextFile(Path("candidates0.csv")))
        << reads[i].second;
    EXPECT_EQ(ReadTextFile(Path(fmt::format("rec{}.ply", i))), ReadTextFile(Path("rec0.ply")))
        << reads[i].second;
  }
  // 8 frames: index 0 is test, 7 train.
  EXPECT_EQ(Rows(Path("candidates0.csv")), 7u * 5u);
}

TEST_F(CaptureCommandTest, TestEverySetsTheSplit) {
  ASSERT_EQ(Run({"candidates",
                 "--train",
                 Path("capture"),
                 "--per-pose",
                 "5",
                 "--test-every",
                 "4",
                 "--out",
                 Path("candidates.csv")}),
            0)
      << stderr_;
  EXPECT_EQ(Rows(Path("candidates.csv")), 6u * 5u);  // indices 0 and 4 are test
  for (const char* n : {"1", "0"}) {
    ExpectError(
        {"candidates", "--train", Path("capture"), "--test-every", n, "--out", Path("bad.csv")},
        fmt::format("--test-every {}: expected N >= 2", n));
  }
  ExpectError({"eval",
               "--gt",
               Path("capture"),
               "--predictions",
               Path("candidates.csv"),
               "--test-every",
               "1"},
              "--test-every 1: expected N >= 2");
  EXPECT_FALSE(fs::exists(Path("bad.csv")));
  // The run config's field, checked where the flag is read.
  EXPECT_NE(Run({"run", "--train", Path("capture"), "--work", Path("work"), "--test-every", "1"}),
            0);
  EXPECT_NE(stderr_.find("test_every"), std::string::npos) << stderr_;
  EXPECT_EQ(std::count(stderr_.begin(), stderr_.end(), '\n'), 1) << stderr_;
  EXPECT_FALSE(fs::exists(Path("work")));
}

TEST_F(CaptureCommandTest, AnEmptyTestSplitIsOneLineNamingTheDatasetAndWhy) {
  // Split files: --test-every does not apply, and the test file lists none.
  fs::rename(Path("capture/transforms.json"), Path("capture/transforms_train.json"));
  WriteFileAtomic(Path("capture/transforms_test.json"), R"({"frames": []})");
  WriteFileAtomic(Path("predictions.csv"), "name,tx,ty,tz,qw,qx,qy,qz\n");
  ExpectError({"eval", "--gt", Path("capture"), "--predictions", Path("predictions.csv")},
              Path("capture") +
                  ": the test split holds no frames (its transforms_test.json lists no frames; "
                  "--test-every applies only without a transforms_test.json)");
  std::vector<std::string> args = Reconstruct(Path("capture"), "rec.ply");
  args.push_back("--eval");
  ExpectError(args, "the test split holds no frames");
  EXPECT_FALSE(fs::exists(Path("rec.ply")));
}

TEST_F(CaptureCommandTest, MissingImagesAreNamedFirstOneFirst) {
  fs::remove(Path("capture/images/frame-5.png"));
  fs::remove(Path("capture/images/frame-2.png"));
  ExpectError(Reconstruct(Path("capture"), "rec.ply"),
              Path("capture/images/frame-2.png") + ": frame 'images/frame-2.png' has no image");
  EXPECT_FALSE(fs::exists(Path("rec.ply")));
  // The regressor's reading of the images names it too.
  ExpectError({"train",
               "--data",
               Path("capture"),
               "--input-size",
               "48x36",
               "--epochs",
               "1",
               "--threads",
               "1",
               "--out",
               Path("model.pt")},
              Path("capture/images/frame-2.png"));
  EXPECT_FALSE(fs::exists(Path("model.pt")));
}

TEST_F(CaptureCommandTest, ImagesOfAnotherSizeThanTheCameraAreRefused) {
  WriteFrame(3, 40, 36);  // another shape
  ExpectError(Reconstruct(Path("capture"), "rec.ply"),
              Path("capture/images/frame-3.png") + ": the image is 40x36, the camera 48x36");
  WriteFrame(3, 24, 18);  // the camera's shape at half the size
  ExpectError(Reconstruct(Path("capture"), "rec.ply"),
              Path("capture/images/frame-3.png") + ": the image is 24x18, the first frame's (" +
                  Path("capture/images/frame-1.png") + ") 48x36");
  EXPECT_FALSE(fs::exists(Path("rec.ply")));
}

// images.bin naming a camera cameras.bin does not hold.
TEST_F(CaptureCommandTest, AnImageOfAnUnknownCameraIsRefused) {
  testing::ColmapModelRecords model = testing::SmallColmapModel(4);
  model.images[1].camera_id = 9;
  CreateDirectories(Path("colmap"));
  WriteFileAtomic(Path("colmap/cameras.bin"), testing::ColmapCamerasBinary(model.cameras));
  WriteFileAtomic(Path("colmap/images.bin"), testing::ColmapImagesBinary(model.images));
  ExpectError({"candidates", "--train", Path("colmap"), "--out", Path("candidates.csv")},
              "CAMERA_ID 9 is not in cameras.bin");
  EXPECT_FALSE(fs::exists(Path("candidates.csv")));
}

}  // namespace
}  // namespace posecompass
