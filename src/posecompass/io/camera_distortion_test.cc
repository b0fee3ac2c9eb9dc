// Distorted cameras in the readers (COLMAP, transforms.json) and the frame
// images they imply (ReadFrameImage).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "posecompass/geometry/camera.h"
#include "posecompass/image/image_io.h"
#include "posecompass/image/undistort.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/dataset_export.h"
#include "posecompass/io/frame_image.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

class CameraDistortionTest : public ::testing::Test {
 protected:
  void Write(const fs::path& relative, const std::string& text) {
    fs::create_directories((dir_ / relative).parent_path());
    WriteFileAtomic(dir_ / relative, text);
  }
  // A COLMAP model of one frame, "a.jpg", seen by camera 1 of `cameras`.
  Dataset ReadColmapWith(const std::string& cameras) {
    Write("images.txt", "1 1 0 0 0 0 0 0 1 a.jpg\n\n2 1 0 0 0 1 0 0 1 b.jpg\n\n");
    Write("cameras.txt", cameras);
    return ReadDataset(dir_, {DatasetFormat::kColmap, Split::kTest});
  }
  std::string ErrorOf(const fs::path& path) {
    try {
      ReadDataset(path);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  TempFolder temp_{"camera_distortion"};
  fs::path dir_ = temp_.path();
};

TEST_F(CameraDistortionTest, ColmapOpenCv) {
  const Dataset dataset =
      ReadColmapWith("1 OPENCV 640 480 500 510 320 240 -0.1 0.02 0.001 -0.002\n");
  ASSERT_TRUE(dataset.intrinsics && dataset.distortion);
  EXPECT_EQ(dataset.intrinsics->fx, 500.0);
  EXPECT_EQ(dataset.intrinsics->fy, 510.0);
  EXPECT_EQ(dataset.intrinsics->cx, 320.0);
  EXPECT_EQ(dataset.intrinsics->cy, 240.0);
  EXPECT_EQ(dataset.distortion->k1, -0.1);
  EXPECT_EQ(dataset.distortion->k2, 0.02);
  EXPECT_EQ(dataset.distortion->p1, 0.001);
  EXPECT_EQ(dataset.distortion->p2, -0.002);
  EXPECT_EQ(dataset.distortion->k3, 0.0);
}

TEST_F(CameraDistortionTest, ColmapRadialAndSimpleRadial) {
  Dataset dataset = ReadColmapWith("1 RADIAL 640 480 500 320 240 -0.1 0.02\n");
  ASSERT_TRUE(dataset.intrinsics && dataset.distortion);
  EXPECT_EQ(dataset.intrinsics->fy, 500.0);
  EXPECT_EQ(dataset.intrinsics->cx, 320.0);
  EXPECT_EQ(dataset.distortion->k1, -0.1);
  EXPECT_EQ(dataset.distortion->k2, 0.02);
  EXPECT_EQ(dataset.distortion->p1, 0.0);
  dataset = ReadColmapWith("1 SIMPLE_RADIAL 640 480 500 320 240 0.05\n");
  ASSERT_TRUE(dataset.distortion);
  EXPECT_EQ(dataset.distortion->k1, 0.05);
  EXPECT_EQ(dataset.distortion->k2, 0.0);
  EXPECT_EQ(dataset.intrinsics->cy, 240.0);
}

TEST_F(CameraDistortionTest, ColmapPinholeZeroAndFisheyeModelsHaveNoDistortion) {
  EXPECT_FALSE(ReadColmapWith("1 PINHOLE 640 480 500 500 320 240\n").distortion);
  EXPECT_FALSE(ReadColmapWith("1 SIMPLE_RADIAL 640 480 500 320 240 0\n").distortion);
  // Read as pinhole with a warning, as before.
  const Dataset fisheye = ReadColmapWith("1 OPENCV_FISHEYE 640 480 500 500 320 240 0.1 0 0 0\n");
  EXPECT_FALSE(fisheye.distortion);
  EXPECT_EQ(fisheye.intrinsics->fy, 500.0);
}

TEST_F(CameraDistortionTest, ColmapBadCoefficientsNameTheLine) {
  Write("images.txt", "1 1 0 0 0 0 0 0 1 a.jpg\n\n");
  Write("cameras.txt", "# cameras\n1 OPENCV 640 480 500 500 320 240 -0.1 0.02 0.001\n");
  std::string error = ErrorOf(dir_);
  EXPECT_NE(error.find("cameras.txt:2"), std::string::npos) << error;
  EXPECT_NE(error.find("needs 8 parameters"), std::string::npos) << error;
  Write("cameras.txt", "1 RADIAL 640 480 500 320 240 nan 0\n");
  error = ErrorOf(dir_);
  EXPECT_NE(error.find("cameras.txt:1"), std::string::npos) << error;
  Write("cameras.txt", "1 SIMPLE_RADIAL 640 480 500 320 240\n");
  EXPECT_NE(ErrorOf(dir_).find("needs 4 parameters"), std::string::npos);
}

TEST_F(CameraDistortionTest, TransformsJsonTopLevelAndPerFrame) {
  const std::string frame = R"({"file_path": "images/a.jpg", "transform_matrix":
      [[1,0,0,0],[0,1,0,0],[0,0,1,2],[0,0,0,1]]})";
  Write("transforms_train.json",
        R"({"w": 64, "h": 48, "fl_x": 50, "fl_y": 51, "cx": 32, "cy": 24,
            "k1": -0.2, "k2": 0.03, "p1": 0.001, "p2": -0.004, "k3": 0.005,
            "camera_model": "OPENCV", "frames": [)" +
            frame + "]}");
  Write("transforms_test.json", R"({"frames": []})");
  Dataset dataset = ReadDataset(dir_);
  ASSERT_TRUE(dataset.intrinsics && dataset.distortion);
  EXPECT_EQ(dataset.intrinsics->fy, 51.0);
  EXPECT_EQ(dataset.distortion->k1, -0.2);
  EXPECT_EQ(dataset.distortion->k2, 0.03);
  EXPECT_EQ(dataset.distortion->p1, 0.001);
  EXPECT_EQ(dataset.distortion->p2, -0.004);
  EXPECT_EQ(dataset.distortion->k3, 0.005);
  // Per frame, without k3 (left out: 0).
  Write("transforms_train.json",
        R"({"frames": [{"file_path": "images/a.jpg", "w": 64, "h": 48, "fl_x": 50,
            "k1": 0.1, "k2": 0, "p1": 0, "p2": 0.002, "transform_matrix":
            [[1,0,0,0],[0,1,0,0],[0,0,1,2],[0,0,0,1]]}]})");
  dataset = ReadDataset(dir_);
  ASSERT_TRUE(dataset.distortion);
  EXPECT_EQ(dataset.distortion->k1, 0.1);
  EXPECT_EQ(dataset.distortion->p2, 0.002);
  EXPECT_EQ(dataset.distortion->k3, 0.0);
  // A coefficient that is not a number names its field.
  Write("transforms_train.json",
        R"({"w": 64, "h": 48, "fl_x": 50, "k1": "x", "frames": [)" + frame + "]}");
  const std::string error = ErrorOf(dir_);
  EXPECT_NE(error.find("transforms_train.json"), std::string::npos) << error;
  EXPECT_NE(error.find("'k1'"), std::string::npos) << error;
}

// A smooth test pattern, 3 channels.
Image Pattern(int width, int height) {
  Image image(width, height, 3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      for (int c = 0; c < 3; ++c) {
        image.at(x, y, c) =
            static_cast<float>(0.5 + 0.4 * std::sin(0.2 * x + c) * std::cos(0.15 * y));
      }
    }
  }
  return image;
}

TEST_F(CameraDistortionTest, ReadFrameImageUndistortsJpegAndPngFrames) {
  const std::string matrix = R"("transform_matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,2],[0,0,0,1]])";
  Write("transforms_train.json",
        R"({"w": 64, "h": 48, "fl_x": 50, "cx": 32, "cy": 24, "k1": -0.3, "frames": [
            {"file_path": "images/a.jpg", )" +
            matrix + R"(}, {"file_path": "images/b.png", )" + matrix +
            R"(}, {"file_path": "images/half.png", )" + matrix + "}]}");
  Write("transforms_test.json", R"({"frames": []})");
  const Image image = Pattern(64, 48);
  fs::create_directories(dir_ / "images");
  WriteJpeg(dir_ / "images" / "a.jpg", image);
  WritePng(dir_ / "images" / "b.png", image);
  WritePng(dir_ / "images" / "half.png", Pattern(32, 24));
  const Dataset dataset = ReadDataset(dir_);
  ASSERT_EQ(dataset.frames.size(), 3u);
  ASSERT_TRUE(dataset.distortion);
  const Intrinsics& camera = *dataset.intrinsics;
  const Image from_jpeg = ReadFrameImage(dataset, dataset.frames[0]);
  EXPECT_EQ(from_jpeg.data,
            UndistortImage(ReadImage(dir_ / "images" / "a.jpg"), camera, *dataset.distortion).data);
  const Image from_png = ReadFrameImage(dataset, dataset.frames[1]);
  EXPECT_EQ(from_png.data,
            UndistortImage(ReadImage(dir_ / "images" / "b.png"), camera, *dataset.distortion).data);
  EXPECT_NE(from_png.data, ReadImage(dir_ / "images" / "b.png").data);
  // An image at half the camera's size is undistorted with the camera scaled to it.
  const Image half = ReadFrameImage(dataset, dataset.frames[2]);
  EXPECT_EQ(half.width, 32);
  EXPECT_EQ(
      half.data,
      UndistortImage(
          ReadImage(dir_ / "images" / "half.png"), camera.Resized(32, 24), *dataset.distortion)
          .data);
  // The export writes the undistorted frames as PNG beside the pinhole calibration.
  ExportOptions options;
  options.layout = ExportLayout::kAce;
  ExportDataset(dataset, {}, std::nullopt, dir_ / "ace", options);
  const Image exported = ReadImage(dir_ / "ace" / "train" / "rgb" / "images-a.png");
  ASSERT_EQ(exported.data.size(), from_jpeg.data.size());
  for (size_t i = 0; i < exported.data.size(); ++i) {
    ASSERT_NEAR(exported.data[i], from_jpeg.data[i], 0.5 / 255 + 1e-6);
  }
  // Without distortion the file is read as it is.
  Dataset pinhole = dataset;
  pinhole.distortion.reset();
  EXPECT_EQ(ReadFrameImage(pinhole, pinhole.frames[1]).data,
            ReadImage(dir_ / "images" / "b.png").data);
}

}  // namespace
}  // namespace posecompass
