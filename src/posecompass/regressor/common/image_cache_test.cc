// The data loader, the fold assignment and the mean pose (no libtorch needed).
#include "posecompass/regressor/common/image_cache.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "posecompass/image/image_io.h"
#include "posecompass/regressor/common/dataset_images.h"
#include "posecompass/regressor/common/training.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

class ImageCacheTest : public ::testing::Test {
 protected:
  // A 4:3 image whose left half is `left` and right half `right` (gray).
  fs::path WriteSplitImage(
      const std::string& name, int width, int height, float left, float right) {
    Image image(width, height, 1);
    for (int y = 0; y < height; ++y) {
      for (int x = 0; x < width; ++x) image.at(x, y) = x < width / 2 ? left : right;
    }
    WritePng(folder_ / name, image);
    return folder_ / name;
  }

  TempFolder temp_{"image_cache"};
  fs::path folder_ = temp_.path();
};

TEST_F(ImageCacheTest, DecodesResizesAndRepeatsGrayChannels) {
  const fs::path a = WriteSplitImage("a.png", 64, 48, 0.2f, 1.0f);
  const fs::path b = WriteSplitImage("b.png", 16, 12, 0.0f, 0.6f);
  const ImageCache cache = LoadImageCache({a, b}, 32, 24);
  ASSERT_EQ(cache.size(), 2u);
  const auto pixel = [&](size_t i, int x, int y, int c) {
    return static_cast<int>(cache.image(i)[(static_cast<size_t>(y) * 32 + x) * 3 + c]);
  };
  for (int c = 0; c < 3; ++c) {
    // 64 -> 32 is a 2x2 block mean: the halves stay exact.
    EXPECT_EQ(pixel(0, 0, 5, c), 51);  // round(255 * 0.2)
    EXPECT_EQ(pixel(0, 31, 5, c), 255);
    // 16 -> 32 grows bilinearly: the ends keep their values.
    EXPECT_EQ(pixel(1, 0, 0, c), 0);
    EXPECT_EQ(pixel(1, 31, 11, c), 153);  // round(255 * 0.6)
  }
  const ImageCache subset = cache.Subset({1});
  ASSERT_EQ(subset.size(), 1u);
  EXPECT_EQ(subset.image(0)[31 * 3], 153);
}

TEST_F(ImageCacheTest, ImagesCarryTheirNamesThroughSubsetsAndJoins) {
  const fs::path a = WriteSplitImage("a.png", 32, 24, 0.2f, 1.0f);
  const fs::path b = WriteSplitImage("b.png", 32, 24, 0.0f, 0.6f);
  ImageCache cache = LoadImageCache({a, b}, 32, 24);
  EXPECT_EQ(cache.names, (std::vector<std::string>{a.string(), b.string()}));
  EXPECT_EQ(cache.Subset({1, 0}).names, (std::vector<std::string>{b.string(), a.string()}));
  ImageCache unnamed;
  unnamed.width = 32;
  unnamed.height = 24;
  unnamed.pixels.assign(unnamed.ImageBytes(), 0);
  EXPECT_EQ(unnamed.name(0), "");
  EXPECT_TRUE(unnamed.Subset({0, 0}).names.empty());
  ImageCache joined = unnamed;
  joined.Append(cache);
  EXPECT_EQ(joined.names, (std::vector<std::string>{"", a.string(), b.string()}));
  cache.Append(unnamed);
  EXPECT_EQ(cache.size(), 3u);
  EXPECT_EQ(cache.name(2), "");
  DatasetImages renders;
  renders.names = {"cand-0-1"};
  renders.images = unnamed;
  renders.QualifyNames("aligned/random");
  EXPECT_EQ(renders.images.names, std::vector<std::string>{"aligned/random/cand-0-1"});
  EXPECT_EQ(renders.names, std::vector<std::string>{"cand-0-1"});
}

TEST_F(ImageCacheTest, NamesTheFirstBadFile) {
  const fs::path good = WriteSplitImage("good.png", 32, 24, 0.5f, 0.5f);
  WriteFileAtomic(folder_ / "broken.png", "not a png");
  const fs::path square = WriteSplitImage("square.png", 30, 30, 0.5f, 0.5f);
  try {
    LoadImageCache({good, folder_ / "broken.png", square}, 32, 24);
    FAIL() << "a broken image decoded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("broken.png"), std::string::npos) << e.what();
  }
  try {
    LoadImageCache({good, square}, 32, 24);
    FAIL() << "a square image passed for a 4:3 input";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("square.png"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("aspect"), std::string::npos) << e.what();
  }
}

// A nerfstudio-style capture: JPEG frames of a distorted camera.
TEST_F(ImageCacheTest, LoadsANerfFolderOfDistortedJpegFrames) {
  const std::string matrix = R"("transform_matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,2],[0,0,0,1]])";
  std::string frames;
  Image image(64, 48, 3);
  for (int y = 0; y < 48; ++y) {
    for (int x = 0; x < 64; ++x) {
      for (int c = 0; c < 3; ++c) image.at(x, y, c) = 0.2f + 0.01f * x + 0.1f * c;
    }
  }
  CreateDirectories(folder_ / "capture" / "images");
  for (int i = 0; i < 9; ++i) {
    const std::string name = "images/frame_" + std::to_string(i) + ".jpg";
    WriteJpeg(folder_ / "capture" / name, image);
    frames +=
        std::string(i == 0 ? "" : ", ") + R"({"file_path": ")" + name + R"(", )" + matrix + "}";
  }
  WriteFileAtomic(folder_ / "capture" / "transforms.json",
                  R"({"w": 64, "h": 48, "fl_x": 60, "cx": 32, "cy": 24, "k1": 0.3, "p1": 0.001,
                      "camera_model": "OPENCV", "frames": [)" +
                      frames + "]}");
  const DatasetImages train = LoadDatasetImages(folder_ / "capture", {}, 32, 24);
  ASSERT_EQ(train.size(), 7u);  // frames 0 and 8 are the every-8th test frames
  EXPECT_EQ(train.names[0], "images/frame_1.jpg");
  ASSERT_EQ(train.images.size(), 7u);
  const auto pixel = [&](int x, int y, int c) {
    return static_cast<int>(train.images.image(0)[(static_cast<size_t>(y) * 32 + x) * 3 + c]);
  };
  // The centre keeps its colour (a horizontal ramp); undoing the pincushion
  // distortion samples the corners outside the captured image: black.
  EXPECT_NEAR(pixel(16, 12, 0), std::lround(255 * (0.2 + 0.01 * 32)), 4);
  EXPECT_EQ(pixel(0, 0, 1), 0);
}

TEST(MeanPoseTest, IgnoresQuaternionSigns) {
  Pose a;
  a.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()));
  a.translation = Eigen::Vector3d(1, 0, 0);
  Pose b;
  b.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()));
  b.rotation.coeffs() *= -1.0;
  b.translation = Eigen::Vector3d(-1, 2, 0);
  const Pose mean = MeanPose({a, b});
  EXPECT_NEAR(GeodesicAngle(mean.rotation, Eigen::Quaterniond::Identity()), 0.0, 1e-12);
  EXPECT_TRUE(mean.translation.isApprox(Eigen::Vector3d(0, 1, 0)));
}

}  // namespace
}  // namespace posecompass
