#include "posecompass/image/image_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "posecompass/image/image_test_util.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

class ImageIoTest : public ::testing::Test {
 protected:
  TempFolder temp_{"image_io"};
  fs::path dir_ = temp_.path();
};

std::string ReadBytes(const fs::path& path) { return ReadTextFile(path); }

// The samples stored in the PNG fixtures (make_fixtures.py, sample_value()).
int SampleValue(int x, int y, int c, int max_value) {
  return (x * 7919 + y * 1543 + c * 331 + (x * y) % 3) % (max_value + 1);
}

void ExpectSamples(const Image& image, int stored_channels, int max_value, int width, int height) {
  ASSERT_EQ(image.width, width);
  ASSERT_EQ(image.height, height);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      for (int c = 0; c < image.channels && c < stored_channels; ++c) {
        const float expected =
            static_cast<float>(SampleValue(x, y, c, max_value)) / static_cast<float>(max_value);
        ASSERT_FLOAT_EQ(image.at(x, y, c), expected) << x << "," << y << "," << c;
      }
    }
  }
}

TEST_F(ImageIoTest, PngRoundTripIsExactForByteValues) {
  for (int channels : {1, 2, 3, 4}) {
    Image image(9, 7, channels);
    for (size_t i = 0; i < image.data.size(); ++i) {
      image.data[i] = static_cast<float>((i * 37) % 256) / 255.0f;
    }
    const fs::path path = dir_ / ("round_trip_" + std::to_string(channels) + ".png");
    WritePng(path, image);
    const Image back = ReadPng(path, /*keep_alpha=*/true);
    ASSERT_EQ(back.channels, channels);
    ASSERT_EQ(back.width, 9);
    ASSERT_EQ(back.height, 7);
    for (size_t i = 0; i < image.data.size(); ++i) ASSERT_EQ(back.data[i], image.data[i]) << i;
  }
}

TEST_F(ImageIoTest, PngQuantisesRoundsAndClamps) {
  Image image(6, 1, 1);
  image.data = {-0.5f, 0.0f, 0.5f / 255.0f - 1e-4f, 0.5f / 255.0f + 1e-4f, 1.0f, 7.0f};
  const fs::path path = dir_ / "clamp.png";
  WritePng(path, image);
  const Image back = ReadPng(path);
  const float expected[] = {0.0f, 0.0f, 0.0f, 1.0f / 255.0f, 1.0f, 1.0f};
  for (int x = 0; x < 6; ++x) EXPECT_EQ(back.at(x, 0), expected[x]) << x;

  Image random = RandomImage(31, 17, 3, 5);
  WritePng(path, random);
  const Image quantised = ReadPng(path);
  for (size_t i = 0; i < random.data.size(); ++i) {
    ASSERT_NEAR(quantised.data[i], random.data[i], 0.5f / 255.0f + 1e-6f);
  }
}

TEST_F(ImageIoTest, PngDropsAlphaUnlessAsked) {
  Image rgba = RandomImage(5, 4, 4, 7);
  const fs::path path = dir_ / "rgba.png";
  WritePng(path, rgba);
  EXPECT_EQ(ReadPng(path).channels, 3);
  EXPECT_EQ(ReadPng(path, true).channels, 4);
  const Image rgb = ReadPng(path);
  const Image full = ReadPng(path, true);
  for (int c = 0; c < 3; ++c) EXPECT_EQ(rgb.at(2, 3, c), full.at(2, 3, c));
}

TEST_F(ImageIoTest, ReadsEveryPngLayout) {
  struct Case {
    const char* file;
    int width, height, stored_channels, max_value, channels, channels_with_alpha;
  };
  const Case cases[] = {
      {"png_gray8.png", 7, 5, 1, 255, 1, 1},
      {"png_gray16.png", 7, 5, 1, 65535, 1, 1},
      {"png_gray1.png", 11, 3, 1, 1, 1, 1},
      {"png_gray4_interlaced.png", 9, 10, 1, 15, 1, 1},
      {"png_gray_alpha8.png", 6, 4, 2, 255, 1, 2},
      {"png_gray_alpha16.png", 6, 4, 2, 65535, 1, 2},
      {"png_rgb8.png", 5, 6, 3, 255, 3, 3},
      {"png_rgb16_interlaced.png", 10, 9, 3, 65535, 3, 3},
      {"png_rgba8.png", 4, 3, 4, 255, 3, 4},
      {"png_rgba16.png", 4, 3, 4, 65535, 3, 4},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.file);
    const Image image = ReadPng(kTestData / c.file);
    EXPECT_EQ(image.channels, c.channels);
    ExpectSamples(image, c.stored_channels, c.max_value, c.width, c.height);
    const Image with_alpha = ReadPng(kTestData / c.file, true);
    EXPECT_EQ(with_alpha.channels, c.channels_with_alpha);
    ExpectSamples(with_alpha, c.stored_channels, c.max_value, c.width, c.height);
  }
}

TEST_F(ImageIoTest, SixteenBitSamplesKeepFullPrecision) {
  const Image image = ReadPng(kTestData / "png_gray16.png");
  // (x=3, y=2): (3 * 7919 + 2 * 1543 + 6 % 3) % 65536 = 26843.
  EXPECT_EQ(image.at(3, 2), 26843.0f / 65535.0f);
}

TEST_F(ImageIoTest, ReadsPaletteWithTransparency) {
  // Palette entry i = (17 i, 255 - 9 i, 41 i % 256), alpha 0, 64, 128, 192
  // for entries 0..3 and 255 for the others (make_fixtures.py).
  const Image rgb = ReadPng(kTestData / "png_palette8.png");
  const Image rgba = ReadPng(kTestData / "png_palette8.png", true);
  ASSERT_EQ(rgb.channels, 3);
  ASSERT_EQ(rgba.channels, 4);
  const int alphas[] = {0, 64, 128, 192};
  for (int y = 0; y < 5; ++y) {
    for (int x = 0; x < 6; ++x) {
      const int i = SampleValue(x, y, 0, 11);
      EXPECT_EQ(rgb.at(x, y, 0), (17.0f * i) / 255.0f);
      EXPECT_EQ(rgb.at(x, y, 1), (255.0f - 9.0f * i) / 255.0f);
      EXPECT_EQ(rgb.at(x, y, 2), static_cast<float>(i * 41 % 256) / 255.0f);
      EXPECT_EQ(rgba.at(x, y, 3), (i < 4 ? alphas[i] : 255) / 255.0f);
    }
  }
}

TEST_F(ImageIoTest, BrokenPngsThrowInputErrorNamingTheFile) {
  const fs::path good = dir_ / "good.png";
  WritePng(good, RandomImage(40, 30, 3, 11));
  const std::string bytes = ReadBytes(good);

  const fs::path truncated = dir_ / "truncated.png";
  WriteBytes(truncated, bytes.substr(0, bytes.size() / 2));
  const fs::path header_only = dir_ / "header_only.png";
  WriteBytes(header_only, bytes.substr(0, 20));
  const fs::path corrupt = dir_ / "corrupt.png";
  std::string flipped = bytes;
  flipped[bytes.size() / 2] = static_cast<char>(flipped[bytes.size() / 2] ^ 0x5a);  // inside IDAT
  WriteBytes(corrupt, flipped);
  const fs::path text = dir_ / "text.png";
  WriteBytes(text, "this is not an image\n");
  const fs::path empty = dir_ / "empty.png";
  WriteBytes(empty, "");

  for (const fs::path& path :
       {truncated, header_only, corrupt, text, empty, fs::path(dir_ / "missing.png")}) {
    SCOPED_TRACE(path.string());
    try {
      ReadPng(path);
      ADD_FAILURE() << "no error";
    } catch (const InputError& error) {
      EXPECT_NE(std::string(error.what()).find(path.string()), std::string::npos) << error.what();
    }
  }
}

TEST_F(ImageIoTest, WritePngRejectsBadImages) {
  EXPECT_THROW(WritePng(dir_ / "empty.png", Image()), InputError);
  EXPECT_THROW(WritePng(dir_ / "five.png", Image(2, 2, 5)), InputError);
  EXPECT_FALSE(fs::exists(dir_ / "five.png"));
}

TEST_F(ImageIoTest, WritesAtomicallyLeavingNoTemporaries) {
  const fs::path path = dir_ / "atomic.png";
  WritePng(path, RandomImage(8, 8, 1, 3));
  WriteNpy(dir_ / "atomic.npy", RandomImage(8, 8, 1, 3));
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir_)) {
    ++files;
    EXPECT_EQ(entry.path().string().find(".tmp"), std::string::npos) << entry.path();
  }
  EXPECT_EQ(files, 2);
}

TEST(NpyTest, HeaderBytesAreExact) {
  const std::string header = NpyHeader({120, 160, 3});
  const std::string dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (120, 160, 3), }";
  ASSERT_EQ(header.size(), 128u);
  EXPECT_EQ(header.substr(0, 6), "\x93NUMPY");
  EXPECT_EQ(header[6], '\x01');
  EXPECT_EQ(header[7], '\x00');
  EXPECT_EQ(static_cast<unsigned char>(header[8]), 118);  // header length, little-endian
  EXPECT_EQ(header[9], '\x00');
  EXPECT_EQ(header.substr(10, dict.size()), dict);
  EXPECT_EQ(header.substr(10 + dict.size(), 117 - dict.size()),
            std::string(117 - dict.size(), ' '));
  EXPECT_EQ(header.back(), '\n');

  const std::string dict2 = "{'descr': '<f4', 'fortran_order': False, 'shape': (4, 5), }";
  EXPECT_EQ(NpyHeader({4, 5}).substr(10, dict2.size()), dict2);
  // A first axis too long for the default room still aligns to 64 bytes.
  EXPECT_EQ(NpyHeader({123456789, 2}).size() % 64, 0u);
}

TEST_F(ImageIoTest, NpyMatchesNumpyBytes) {
  // Saved by numpy's np.save in make_fixtures.py.
  Image hwc(3, 2, 3);
  for (int i = 0; i < 18; ++i) hwc.data[i] = static_cast<float>(i) / 8.0f - 1.0f;
  Image hw(5, 4, 1);
  for (int i = 0; i < 20; ++i) hw.data[i] = static_cast<float>(i) * 0.25f;
  WriteNpy(dir_ / "hwc.npy", hwc);
  WriteNpy(dir_ / "hw.npy", hw);
  EXPECT_EQ(ReadBytes(dir_ / "hwc.npy"), ReadBytes(kTestData / "npy_3x2x3.npy"));
  EXPECT_EQ(ReadBytes(dir_ / "hw.npy"), ReadBytes(kTestData / "npy_5x4.npy"));
}

TEST_F(ImageIoTest, NpyRoundTrip) {
  for (int channels : {1, 3, 4}) {
    const Image image = RandomImage(13, 6, channels, 17 + channels);
    const fs::path path = dir_ / "round_trip.npy";
    WriteNpy(path, image);
    const Image back = ReadNpy(path);
    EXPECT_EQ(back.width, 13);
    EXPECT_EQ(back.height, 6);
    EXPECT_EQ(back.channels, channels);
    EXPECT_EQ(back.data, image.data);
  }
  const Image numpy = ReadNpy(kTestData / "npy_3x2x3.npy");
  EXPECT_EQ(numpy.width, 3);
  EXPECT_EQ(numpy.height, 2);
  EXPECT_EQ(numpy.channels, 3);
  EXPECT_EQ(numpy.at(1, 1, 2), 14.0f / 8.0f - 1.0f);
}

TEST_F(ImageIoTest, BadNpyThrowsInputError) {
  const fs::path good = dir_ / "good.npy";
  WriteNpy(good, RandomImage(4, 3, 1, 1));
  const std::string bytes = ReadBytes(good);
  auto expect_error = [&](const std::string& contents, const std::string& needle) {
    const fs::path path = dir_ / "bad.npy";
    WriteBytes(path, contents);
    try {
      ReadNpy(path);
      ADD_FAILURE() << "no error for " << needle;
    } catch (const InputError& error) {
      const std::string message = error.what();
      EXPECT_NE(message.find(path.string()), std::string::npos) << message;
      EXPECT_NE(message.find(needle), std::string::npos) << message;
    }
  };
  expect_error("not numpy", "magic");
  expect_error(bytes.substr(0, bytes.size() - 4), "data bytes");
  std::string f8 = bytes;
  f8.replace(f8.find("<f4"), 3, "<f8");
  expect_error(f8, "dtype");
  std::string fortran = bytes;
  fortran.replace(fortran.find("False"), 5, "True ");
  expect_error(fortran, "Fortran");
  std::string shape = bytes;
  shape.replace(shape.find("(3, 4)"), 6, "(12,) ");
  expect_error(shape, "shape");
}

}  // namespace
}  // namespace posecompass
