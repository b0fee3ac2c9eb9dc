#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "posecompass/image/image_io.h"
#include "posecompass/image/image_test_util.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

// A smooth colour pattern: JPEG keeps it within a few levels.
Image SmoothImage(int width, int height, int channels) {
  Image image(width, height, channels);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      for (int c = 0; c < channels; ++c) {
        image.at(x, y, c) =
            static_cast<float>(0.5 + 0.35 * std::sin(0.11 * x + 0.7 * c) * std::cos(0.07 * y));
      }
    }
  }
  return image;
}

// The message of the InputError that `read` throws ("" if none).
template <typename Read>
std::string ErrorOf(Read read) {
  try {
    read();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

class JpegIoTest : public ::testing::Test {
 protected:
  TempFolder temp_{"jpeg_io"};
};

TEST_F(JpegIoTest, RgbRoundTripWithinTolerance) {
  const Image image = SmoothImage(64, 48, 3);
  const fs::path path = temp_ / "smooth.jpg";
  WriteJpeg(path, image, 95);
  const Image read = ReadJpeg(path);
  ASSERT_EQ(read.width, 64);
  ASSERT_EQ(read.height, 48);
  ASSERT_EQ(read.channels, 3);
  double max_error = 0.0;
  double sum_error = 0.0;
  for (size_t i = 0; i < image.data.size(); ++i) {
    const double error = std::abs(double{read.data[i]} - image.data[i]);
    max_error = std::max(max_error, error);
    sum_error += error;
  }
  // Quality 95, 4:4:4, smooth content: within 6 levels, under 1.5 on average.
  EXPECT_LT(max_error, 6.0 / 255.0);
  EXPECT_LT(sum_error / image.data.size(), 1.5 / 255.0);
  EXPECT_GT(max_error, 0.0);  // it did go through the lossy codec
}

TEST_F(JpegIoTest, GrayJpegBecomesThreeEqualChannels) {
  const Image gray = SmoothImage(40, 30, 1);
  const fs::path path = temp_ / "gray.jpg";
  WriteJpeg(path, gray, 95);
  const Image read = ReadImage(path);
  ASSERT_EQ(read.channels, 3);
  for (int y = 0; y < 30; ++y) {
    for (int x = 0; x < 40; ++x) {
      EXPECT_EQ(read.at(x, y, 0), read.at(x, y, 1));
      EXPECT_EQ(read.at(x, y, 0), read.at(x, y, 2));
      EXPECT_NEAR(read.at(x, y, 0), gray.at(x, y), 4.0 / 255.0);
    }
  }
}

TEST_F(JpegIoTest, ReadImageChoosesBySignatureNotExtension) {
  const Image image = SmoothImage(16, 12, 3);
  const fs::path jpeg_named_png = temp_ / "really_a_jpeg.png";
  const fs::path png_named_jpg = temp_ / "really_a_png.jpg";
  WriteJpeg(jpeg_named_png, image);
  WritePng(png_named_jpg, image);
  const Image from_jpeg = ReadImage(jpeg_named_png);
  const Image from_png = ReadImage(png_named_jpg);
  EXPECT_EQ(from_jpeg.width, 16);
  EXPECT_EQ(from_png.data, ReadPng(png_named_jpg).data);
  EXPECT_EQ(from_jpeg.data, ReadJpeg(jpeg_named_png).data);
}

TEST_F(JpegIoTest, TruncatedJpegIsAnInputErrorNamingTheFile) {
  const fs::path whole = temp_ / "whole.jpg";
  WriteJpeg(whole, SmoothImage(64, 48, 3));
  const std::string bytes = ReadTextFile(whole);
  for (const size_t keep : {size_t{3}, size_t{20}, bytes.size() / 2, bytes.size() - 2}) {
    const fs::path cut = temp_ / ("cut_" + std::to_string(keep) + ".jpg");
    WriteBytes(cut, bytes.substr(0, keep));
    const std::string error = ErrorOf([&] { ReadImage(cut); });
    EXPECT_NE(error.find(cut.string()), std::string::npos) << keep << ": " << error;
    EXPECT_EQ(error.find('\n'), std::string::npos) << error;
  }
}

TEST_F(JpegIoTest, CorruptJpegIsAnInputError) {
  const fs::path whole = temp_ / "whole.jpg";
  WriteJpeg(whole, SmoothImage(64, 48, 3));
  std::string bytes = ReadTextFile(whole);
  // Overwrite the frame header's marker (SOF0, FF C0) so no frame is found.
  const size_t sof = bytes.find(std::string("\xFF\xC0", 2));
  ASSERT_NE(sof, std::string::npos);
  bytes[sof + 1] = '\x01';
  const fs::path bad = temp_ / "corrupt.jpg";
  WriteBytes(bad, bytes);
  const std::string error = ErrorOf([&] { ReadImage(bad); });
  EXPECT_NE(error.find(bad.string()), std::string::npos) << error;
  EXPECT_NE(error.find("invalid JPEG"), std::string::npos) << error;
}

TEST_F(JpegIoTest, NonImageFilesAreInputErrors) {
  const fs::path text = temp_ / "notes.jpg";
  WriteBytes(text, "hello, not an image\n");
  const std::string error = ErrorOf([&] { ReadImage(text); });
  EXPECT_NE(error.find(text.string()), std::string::npos) << error;
  EXPECT_NE(error.find("not a PNG or JPEG"), std::string::npos) << error;
  EXPECT_NE(ErrorOf([&] { ReadImage(temp_ / "missing.jpg"); }).find("missing.jpg"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { ReadJpeg(text); }).find("not a JPEG"), std::string::npos);
  const fs::path empty = temp_ / "empty.png";
  WriteBytes(empty, "");
  EXPECT_NE(ErrorOf([&] { ReadImage(empty); }).find(empty.string()), std::string::npos);
}

TEST_F(JpegIoTest, WriteRejectsBadInput) {
  EXPECT_THROW(WriteJpeg(temp_ / "a.jpg", Image(4, 4, 4)), InputError);
  EXPECT_THROW(WriteJpeg(temp_ / "b.jpg", Image(4, 4, 3), 0), InputError);
  EXPECT_THROW(WriteJpeg(temp_ / "c.jpg", Image()), InputError);
}

}  // namespace
}  // namespace posecompass
