// A dataset's frames with their images decoded at a network's input size.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "posecompass/geometry/pose.h"
#include "posecompass/io/dataset.h"
#include "posecompass/regressor/common/image_cache.h"

namespace posecompass {

struct DatasetImages {
  std::vector<std::string> names;  // frame names, in frame order
  std::vector<Pose> poses;         // world_from_cam
  ImageCache images;               // [N, height, width, 3]

  size_t size() const { return names.size(); }
  // Appends another set (same image size).
  void Append(const DatasetImages& other);
  // Names the images (not `names`, which stay the frames' own) "<prefix>/<name>":
  // a render folder's frames beside the real ones (ImageCache's names).
  void QualifyNames(const std::string& prefix);
};

// Reads a dataset (any format of io/dataset.h, render folders included) and
// decodes its images. Throws InputError when the split has no frames or an
// image is bad.
DatasetImages LoadDatasetImages(const std::filesystem::path& path,
                                const DatasetOptions& options,
                                int width,
                                int height);

}  // namespace posecompass
