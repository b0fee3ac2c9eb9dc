#include "posecompass/io/render_folder.h"

#include "posecompass/io/dataset.h"
#include "posecompass/util/files.h"

namespace posecompass {

namespace fs = std::filesystem;

std::string RenderImageName(const std::string& name) { return "images/" + name + ".png"; }

RenderFolderWriter::RenderFolderWriter(fs::path folder, std::vector<std::string> extra_columns)
    : folder_(std::move(folder)) {
  table_.extra_columns = {"image"};
  table_.extra_columns.insert(
      table_.extra_columns.end(), extra_columns.begin(), extra_columns.end());
  CreateDirectories(folder_);
}

fs::path RenderFolderWriter::Add(const std::string& name,
                                 const Pose& world_from_cam,
                                 const std::string& image,
                                 std::vector<std::string> extra) {
  extra.insert(extra.begin(), image);
  table_.Add(name, world_from_cam, std::move(extra));
  if (image.empty()) return {};
  const fs::path path = folder_ / image;
  CreateDirectories(path.parent_path());
  return path;
}

void RenderFolderWriter::Write(const Intrinsics* camera, const std::string& table_name) const {
  WritePoseTable(folder_ / table_name, table_);
  if (camera != nullptr) WriteCameraJson(folder_ / "camera.json", *camera);
}

}  // namespace posecompass
