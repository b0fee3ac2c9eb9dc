#include "posecompass/reconstruct/views.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "posecompass/image/image_io.h"
#include "posecompass/image/resize.h"
#include "posecompass/io/colmap_points.h"
#include "posecompass/io/frame_image.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/numbers.h"
#include "posecompass/util/progress.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

Image AsRgb(Image image) {
  if (image.channels == 3) return image;
  Image rgb(image.width, image.height, 3);
  for (size_t i = 0; i < image.pixels(); ++i) {
    const float v = image.data[i * image.channels];
    for (int c = 0; c < 3; ++c) rgb.data[3 * i + c] = v;
  }
  return rgb;
}

// frame-XXXXXX.color.png -> frame-XXXXXX.depth.png; empty when not 7-Scenes-like.
fs::path DepthPathOf(const fs::path& image) {
  const std::string name = image.filename().string();
  const std::string suffix = ".color.png";
  if (name.size() <= suffix.size() ||
      name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0) {
    return {};
  }
  return image.parent_path() / (name.substr(0, name.size() - suffix.size()) + ".depth.png");
}

}  // namespace

TrainingViews LoadTrainingViews(const Dataset& dataset, int width) {
  PC_CHECK_INPUT(!dataset.frames.empty(), "{}: the dataset has no frames", dataset.root.string());
  PC_CHECK_INPUT(dataset.intrinsics.has_value(),
                 "{}: reconstruction needs the camera intrinsics and this dataset carries none",
                 dataset.root.string());
  PC_CHECK_INPUT(width >= 0, "--width must be >= 0 (got {})", width);
  CheckPinholeImages(dataset);
  std::error_code ec;
  // image_path already holds the dataset's path as it was given (Frame): it is
  // read as it is, as ReadFrameImage reads it, never joined to the root again.
  for (const Frame& frame : dataset.frames) {
    const fs::path& path = frame.image_path;
    PC_CHECK_INPUT(fs::is_regular_file(path, ec),
                   "{}: frame '{}' has no image; reconstruction needs the training frames' images "
                   "(poses alone cannot be reconstructed)",
                   path.string(),
                   frame.name);
  }
  TrainingViews views;
  const Intrinsics full = *dataset.intrinsics;
  views.camera = width > 0 ? full.ScaledToWidth(width) : full;
  views.poses = dataset.Poses();
  views.images.resize(dataset.frames.size());
  std::vector<std::pair<int, int>> stored_sizes(dataset.frames.size());
  ProgressBar progress("loading images", static_cast<long long>(dataset.frames.size()));
  tbb::parallel_for(size_t{0}, dataset.frames.size(), [&](size_t i) {
    Image image = AsRgb(ReadFrameImage(dataset, dataset.frames[i]));
    stored_sizes[i] = {image.width, image.height};
    PC_CHECK_INPUT(std::abs(image.width * full.height - image.height * full.width) <=
                       0.02 * full.width * full.height,
                   "{}: the image is {}x{}, the camera {}x{}",
                   dataset.frames[i].image_path.string(),
                   image.width,
                   image.height,
                   full.width,
                   full.height);
    if (image.width != views.camera.width || image.height != views.camera.height) {
      image = ResizeArea(image, views.camera.width, views.camera.height);
    }
    views.images[i] = std::move(image);
    progress.Advance();
  });
  // One camera for every frame: images of several sizes are refused, the
  // first one that differs named.
  for (size_t i = 1; i < stored_sizes.size(); ++i) {
    PC_CHECK_INPUT(stored_sizes[i] == stored_sizes[0],
                   "{}: the image is {}x{}, the first frame's ({}) {}x{}; every frame must have "
                   "the same size",
                   dataset.frames[i].image_path.string(),
                   stored_sizes[i].first,
                   stored_sizes[i].second,
                   dataset.frames[0].image_path.string(),
                   stored_sizes[0].first,
                   stored_sizes[0].second);
  }
  progress.Finish();
  return views;
}

InitialPoints ReadColmapPoints(const Dataset& dataset) {
  InitialPoints points;
  if (dataset.format != DatasetFormat::kColmap) return points;
  const ColmapPoints colmap = ReadColmapSparsePoints(dataset.root);
  for (size_t i = 0; i < colmap.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      points.positions.push_back(static_cast<float>(colmap.positions[i][a]));
    }
    for (int c = 0; c < 3; ++c) {
      points.colors.push_back(static_cast<float>(colmap.colors[i][c] / 255.0));
    }
  }
  return points;
}

InitialPoints DepthPoints(const Dataset& dataset, const TrainingViews& views, int count) {
  InitialPoints points;
  std::vector<fs::path> depth_paths;
  for (const Frame& frame : dataset.frames) {
    const fs::path depth = DepthPathOf(frame.image_path);
    std::error_code ec;
    if (depth.empty() || !fs::is_regular_file(depth, ec)) return points;
    depth_paths.push_back(depth);
  }
  const Intrinsics& cam = views.camera;
  // A grid stride that gives about `count` samples over all frames.
  const double per_frame = std::max(1.0, static_cast<double>(count) / depth_paths.size());
  const int stride = std::max(1,
                              static_cast<int>(std::floor(std::sqrt(static_cast<double>(cam.width) *
                                                                    cam.height / per_frame))));
  std::vector<InitialPoints> per_view(depth_paths.size());
  tbb::parallel_for(size_t{0}, depth_paths.size(), [&](size_t v) {
    const Image depth = ReadPng(depth_paths[v]);
    PC_CHECK_INPUT(
        depth.channels == 1, "{}: a depth image must be one channel", depth_paths[v].string());
    const Image& colour = views.images[v];
    for (int y = stride / 2; y < cam.height; y += stride) {
      for (int x = stride / 2; x < cam.width; x += stride) {
        // The depth pixel under this training pixel's centre.
        const int dx =
            std::min(depth.width - 1, static_cast<int>((x + 0.5) * depth.width / cam.width));
        const int dy =
            std::min(depth.height - 1, static_cast<int>((y + 0.5) * depth.height / cam.height));
        const double millimetres = std::round(depth.at(dx, dy) * 65535.0);
        if (millimetres <= 0 || millimetres >= 65535) continue;
        const double z = millimetres / 1000.0;
        const Eigen::Vector3d in_cam(
            (x + 0.5 - cam.cx) / cam.fx * z, (y + 0.5 - cam.cy) / cam.fy * z, z);
        const Eigen::Vector3d world = views.poses[v] * in_cam;
        for (int a = 0; a < 3; ++a) {
          per_view[v].positions.push_back(static_cast<float>(world[a]));
          per_view[v].colors.push_back(std::clamp(colour.at(x, y, a), 0.0f, 1.0f));
        }
      }
    }
  });
  for (const InitialPoints& p : per_view) {
    points.positions.insert(points.positions.end(), p.positions.begin(), p.positions.end());
    points.colors.insert(points.colors.end(), p.colors.begin(), p.colors.end());
  }
  return points;
}

InitialPoints ChooseInitialPoints(const Dataset& dataset,
                                  const TrainingViews& views,
                                  const InitOptions& options,
                                  std::string* description) {
  const double extent = SceneExtent(views.poses);
  const auto random = [&] {
    *description = "random: " + std::to_string(options.random_points) +
                   " points in the training frusta at depths " +
                   fmt::format("{:.3g}", options.random_near * extent) + " to " +
                   fmt::format("{:.3g}", options.random_far * extent);
    return RandomPointsInFrusta(views,
                                options.random_points,
                                options.random_near * extent,
                                options.random_far * extent,
                                options.seed);
  };
  if (options.mode == InitMode::kRandom) return random();
  if (options.mode == InitMode::kAuto || options.mode == InitMode::kPoints) {
    InitialPoints points = ReadColmapPoints(dataset);
    if (points.size() > 0) {
      *description = "points: " + std::to_string(points.size()) + " COLMAP points from " +
                     ColmapPointsPath(dataset.root).string();
      return points;
    }
    PC_CHECK_INPUT(
        options.mode == InitMode::kAuto,
        "{}: --init points needs COLMAP's points3D.txt beside images.txt (or points3D.bin "
        "beside images.bin); none found",
        dataset.root.string());
  }
  InitialPoints points = DepthPoints(dataset, views, options.random_points);
  if (points.size() > 0) {
    *description =
        "depth: " + std::to_string(points.size()) + " points from the frames' depth images";
    return points;
  }
  PC_CHECK_INPUT(options.mode == InitMode::kAuto,
                 "{}: --init depth needs a registered depth image for every frame "
                 "(7-Scenes frame-XXXXXX.depth.png); none found",
                 dataset.root.string());
  // A capture with poses and images only (a transforms.json, a COLMAP model
  // without points3D): auto starts as --init random would, and says so.
  InitialPoints points_at_random = random();
  spdlog::warn(
      "{}: no COLMAP points3D.txt or points3D.bin and no depth images; starting from "
      "{} random points in the training frusta (--init random)",
      dataset.root.string(),
      options.random_points);
  return points_at_random;
}

}  // namespace posecompass
