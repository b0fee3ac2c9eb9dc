// A render folder (DESIGN §7): images with their poses, a dataset that every
// command reads as a pose CSV:
//   poses.csv    name, the pose (world_from_cam), `image` (the image file,
//                relative to the folder) and any further columns
//   camera.json  the intrinsics of the images, when known
//   the images themselves, at the paths of the image column.
// `render`, `run`, `align`, the demo and the toy scene all write them with this.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/io/pose_table.h"

namespace posecompass {

// Where the folders `run` and the generators write keep frame `name`'s image:
// "images/<name>.png".
std::string RenderImageName(const std::string& name);

class RenderFolderWriter {
 public:
  // `extra_columns` follow the image column.
  explicit RenderFolderWriter(std::filesystem::path folder,
                              std::vector<std::string> extra_columns = {});

  // Adds a frame whose image the caller writes at the returned path
  // (folder / image, its parent folders created); an empty `image` leaves the
  // frame without one. `extra` has one value per extra column.
  std::filesystem::path Add(const std::string& name,
                            const Pose& world_from_cam,
                            const std::string& image,
                            std::vector<std::string> extra = {});

  // Writes the table as `table_name` and, when `camera` is given, camera.json.
  void Write(const Intrinsics* camera, const std::string& table_name = "poses.csv") const;

  const std::filesystem::path& folder() const { return folder_; }
  const PoseTable& table() const { return table_; }

 private:
  std::filesystem::path folder_;
  PoseTable table_;
};

}  // namespace posecompass
