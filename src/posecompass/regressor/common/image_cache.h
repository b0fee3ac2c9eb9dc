// The regressor's data loader: images decoded and resized to the network's
// input size in parallel (TBB), kept in memory as bytes for every epoch.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "posecompass/io/dataset.h"

namespace posecompass {

// Each image may carry its frame's name: the map-relative model tells its
// training frames by name (a query whose name is a training frame's gets that
// frame's kept map). Names are the dataset's frame names (for the usual
// formats the image path relative to the dataset root, so unique within a
// dataset); images that join them from elsewhere (renders) are named by their
// folder as well (DatasetImages::QualifyNames), so that they never take a
// training frame's name. An image without a name (an empty one, or a cache
// with no names) is never taken for a training frame.
struct ImageCache {
  int width = 0;  // pixels
  int height = 0;
  std::vector<std::uint8_t> pixels;  // [N, height, width, 3], round(255 * value)
  std::vector<std::string> names;    // [N] frame names, or empty: no image is named

  size_t size() const {
    const size_t per_image = ImageBytes();
    return per_image == 0 ? 0 : pixels.size() / per_image;
  }
  size_t ImageBytes() const { return static_cast<size_t>(width) * height * 3; }
  const std::uint8_t* image(size_t i) const { return pixels.data() + i * ImageBytes(); }
  std::uint8_t* image(size_t i) { return pixels.data() + i * ImageBytes(); }
  // The name of image i ("" when it has none).
  const std::string& name(size_t i) const;

  // The images at `indices`, in that order, with their names.
  ImageCache Subset(const std::vector<int>& indices) const;
  // Appends the images of `other` (same size) with their names (unnamed
  // images of either side stay unnamed).
  void Append(const ImageCache& other);
};

// Aspect ratios (width / height) closer than this relative amount count as equal.
inline constexpr double kAspectTolerance = 0.02;

// Decodes every image (PNG or JPEG, ReadImage) and resizes it to width x
// height (gray images become RGB). Throws InputError naming the first bad file
// (in list order): one that does not decode, or whose aspect ratio differs from
// width / height by more than kAspectTolerance. `label` names the progress bar.
ImageCache LoadImageCache(const std::vector<std::filesystem::path>& paths,
                          int width,
                          int height,
                          const char* label = "loading images");

// The same for every frame of `dataset`, in frame order, each read with
// ReadFrameImage (undistorted to the dataset's pinhole camera), named by the
// frame's name.
ImageCache LoadImageCache(const Dataset& dataset,
                          int width,
                          int height,
                          const char* label = "loading images");

}  // namespace posecompass
