// A native pose CSV as a dataset: one split; an optional `image` column names each
// frame's image relative to the CSV's folder (what `render` writes), else the
// frame name is taken as the image path.
#include "posecompass/io/pose_table.h"
#include "posecompass/io/readers.h"

namespace posecompass::internal {

namespace fs = std::filesystem;

Dataset ReadPoseCsvDataset(const fs::path& path) {
  std::error_code ec;
  const fs::path file = fs::is_directory(path, ec) ? path / "poses.csv" : path;
  const PoseTable table = ReadPoseTable(file);
  Dataset dataset;
  dataset.root = file.parent_path();
  const int image_column = table.ExtraColumn("image");
  for (size_t i = 0; i < table.size(); ++i) {
    Frame frame;
    frame.name = table.names[i];
    frame.world_from_cam = table.poses[i];
    const std::string image =
        image_column >= 0 && !table.extras[i][static_cast<size_t>(image_column)].empty()
            ? table.extras[i][static_cast<size_t>(image_column)]
            : frame.name;
    frame.image_path = dataset.root / image;
    dataset.frames.push_back(std::move(frame));
  }
  const fs::path camera = dataset.root / "camera.json";
  if (fs::is_regular_file(camera, ec)) dataset.intrinsics = ReadCamera(camera);
  return dataset;
}

}  // namespace posecompass::internal
