// Helpers shared by the image module's tests (image_test).
#pragma once

#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "posecompass/image/image.h"

namespace posecompass {

// The fixtures in testdata/ (make_fixtures.py writes them).
inline const std::filesystem::path kTestData = POSECOMPASS_IMAGE_TESTDATA;

// Writes `bytes` to `path` as they are (a file to read back, corrupt or not).
inline void WriteBytes(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// Uniform values in [0, 1), fixed by `seed`.
inline Image RandomImage(int width, int height, int channels, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  Image image(width, height, channels);
  for (float& v : image.data) v = uniform(rng);
  return image;
}

// One channel of uniform values in [lo, hi), fixed by `seed`.
inline Image RandomGrayImage(
    int width, int height, unsigned seed, float lo = 0.0f, float hi = 1.0f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> uniform(lo, hi);
  Image image(width, height, 1);
  for (float& v : image.data) v = uniform(rng);
  return image;
}

}  // namespace posecompass
