#include "posecompass/regressor/common/image_cache.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <optional>
#include <string>

#include "posecompass/image/image_io.h"
#include "posecompass/image/resize.h"
#include "posecompass/io/frame_image.h"
#include "posecompass/util/error.h"
#include "posecompass/util/progress.h"

namespace posecompass {

namespace fs = std::filesystem;

const std::string& ImageCache::name(size_t i) const {
  static const std::string kNone;
  return i < names.size() ? names[i] : kNone;
}

ImageCache ImageCache::Subset(const std::vector<int>& indices) const {
  ImageCache subset;
  subset.width = width;
  subset.height = height;
  subset.pixels.resize(indices.size() * ImageBytes());
  for (size_t k = 0; k < indices.size(); ++k) {
    std::copy_n(image(static_cast<size_t>(indices[k])), ImageBytes(), subset.image(k));
  }
  if (!names.empty()) {
    for (const int i : indices) subset.names.push_back(name(static_cast<size_t>(i)));
  }
  return subset;
}

void ImageCache::Append(const ImageCache& other) {
  if (other.size() == 0) return;
  if (size() == 0) {
    width = other.width;
    height = other.height;
  }
  PC_CHECK_INPUT(other.width == width && other.height == height,
                 "cannot join images of {}x{} and {}x{}",
                 width,
                 height,
                 other.width,
                 other.height);
  const size_t before = size();
  if (!names.empty() || !other.names.empty()) {
    names.resize(before);  // "" for images without names
    for (size_t i = 0; i < other.size(); ++i) names.push_back(other.name(i));
  }
  pixels.insert(pixels.end(), other.pixels.begin(), other.pixels.end());
}

namespace {

// Resizes one decoded image into `out` ([height, width, 3] bytes).
void StoreOne(
    const Image& decoded, const fs::path& path, int width, int height, std::uint8_t* out) {
  PC_CHECK_INPUT(decoded.width > 0 && decoded.height > 0, "{}: empty image", path.string());
  const double aspect = static_cast<double>(decoded.width) / decoded.height;
  const double wanted = static_cast<double>(width) / height;
  PC_CHECK_INPUT(
      std::abs(aspect / wanted - 1.0) <= kAspectTolerance,
      "{}: image is {}x{} (aspect {:.3f}) but the network input is {}x{} (aspect {:.3f}); "
      "use images of that shape (the image kind's input: train --input-size, run "
      "--input-width/--input-height; the map-relative kind's follows the camera)",
      path.string(),
      decoded.width,
      decoded.height,
      aspect,
      width,
      height,
      wanted);
  // Area averaging where the image shrinks (no aliasing), bilinear where it grows.
  const Image resized = width < decoded.width ? ResizeArea(decoded, width, height)
                                              : ResizeBilinear(decoded, width, height);
  for (size_t p = 0; p < resized.pixels(); ++p) {
    for (int c = 0; c < 3; ++c) {
      // Gray images repeat their one channel.
      const int source = resized.channels == 1 ? 0 : c;
      const float value = resized.data[p * static_cast<size_t>(resized.channels) + source];
      out[p * 3 + c] =
          static_cast<std::uint8_t>(std::lround(255.0f * std::clamp(value, 0.0f, 1.0f)));
    }
  }
}

// Reads image i of `count` with `read(i, out)` in parallel, then throws the
// first error in index order.
template <typename Read>
ImageCache LoadInParallel(size_t count, int width, int height, const char* label, Read read) {
  PC_CHECK_INPUT(width > 0 && height > 0, "image size {}x{} must be positive", width, height);
  ImageCache cache;
  cache.width = width;
  cache.height = height;
  cache.pixels.resize(count * cache.ImageBytes());
  std::vector<std::optional<std::string>> errors(count);
  ProgressBar progress(label, static_cast<long long>(count));
  tbb::parallel_for(size_t{0}, count, [&](size_t i) {
    try {
      read(i, cache.image(i));
    } catch (const std::exception& e) {
      errors[i] = e.what();
    }
    progress.Advance();
  });
  progress.Finish();
  for (const auto& error : errors) {
    if (error) throw InputError(*error);
  }
  return cache;
}

}  // namespace

ImageCache LoadImageCache(const std::vector<fs::path>& paths,
                          int width,
                          int height,
                          const char* label) {
  ImageCache cache =
      LoadInParallel(paths.size(), width, height, label, [&](size_t i, std::uint8_t* out) {
        StoreOne(ReadImage(paths[i]), paths[i], width, height, out);
      });
  for (const fs::path& path : paths) cache.names.push_back(path.string());
  return cache;
}

ImageCache LoadImageCache(const Dataset& dataset, int width, int height, const char* label) {
  ImageCache cache =
      LoadInParallel(dataset.frames.size(), width, height, label, [&](size_t i, std::uint8_t* out) {
        const Frame& frame = dataset.frames[i];
        StoreOne(ReadFrameImage(dataset, frame), frame.image_path, width, height, out);
      });
  for (const Frame& frame : dataset.frames) cache.names.push_back(frame.name);
  return cache;
}

}  // namespace posecompass
