#include "posecompass/regressor/common/dataset_images.h"

#include <spdlog/spdlog.h>

#include "posecompass/util/error.h"

namespace posecompass {

void DatasetImages::Append(const DatasetImages& other) {
  names.insert(names.end(), other.names.begin(), other.names.end());
  poses.insert(poses.end(), other.poses.begin(), other.poses.end());
  images.Append(other.images);
}

void DatasetImages::QualifyNames(const std::string& prefix) {
  images.names.clear();
  for (const std::string& name : names) images.names.push_back(prefix + "/" + name);
}

DatasetImages LoadDatasetImages(const std::filesystem::path& path,
                                const DatasetOptions& options,
                                int width,
                                int height) {
  const Dataset dataset = ReadDataset(path, options);
  PC_CHECK_INPUT(!dataset.frames.empty(),
                 "{}: no frames in the {} split",
                 path.string(),
                 SplitName(options.split));
  DatasetImages result;
  for (const Frame& frame : dataset.frames) {
    result.names.push_back(frame.name);
    result.poses.push_back(frame.world_from_cam);
  }
  spdlog::info("{}: {} frames, decoding at {}x{}{}",
               path.string(),
               dataset.frames.size(),
               width,
               height,
               dataset.distortion ? " (undistorted)" : "");
  result.images = LoadImageCache(dataset, width, height);
  return result;
}

}  // namespace posecompass
