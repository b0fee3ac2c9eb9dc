#include "posecompass/io/render_folder.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "posecompass/io/dataset.h"
#include "posecompass/util/files.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

TEST(RenderFolderWriter, WritesADatasetThatReadsBack) {
  const fs::path folder =
      fs::temp_directory_path() / ("pc_render_folder_" + std::to_string(getpid()));
  fs::remove_all(folder);
  Intrinsics camera;
  camera.width = 8;
  camera.height = 6;
  camera.fx = camera.fy = 7.0;
  camera.cx = 4.0;
  camera.cy = 3.0;
  RenderFolderWriter writer(folder, {"reference"});
  Pose pose;
  pose.translation = Eigen::Vector3d(1.0, 2.0, 3.0);
  const fs::path image = writer.Add("cand-0-1", pose, RenderImageName("cand-0-1"), {"real-7"});
  EXPECT_EQ(image, folder / "images" / "cand-0-1.png");
  EXPECT_TRUE(fs::is_directory(folder / "images"));  // ready for the caller's image
  writer.Add("nested/frame", pose, "deep/frame.png", {"real-8"});
  EXPECT_TRUE(fs::is_directory(folder / "deep"));
  writer.Write(&camera);

  EXPECT_EQ(ReadTextFile(folder / "poses.csv"),
            "name,tx,ty,tz,qw,qx,qy,qz,image,reference\n"
            "cand-0-1,1,2,3,1,0,0,0,images/cand-0-1.png,real-7\n"
            "nested/frame,1,2,3,1,0,0,0,deep/frame.png,real-8\n");
  const Dataset dataset = ReadDataset(folder);
  ASSERT_EQ(dataset.frames.size(), 2u);
  EXPECT_EQ(dataset.frames[1].image_path, folder / "deep/frame.png");
  ASSERT_TRUE(dataset.intrinsics.has_value());
  EXPECT_EQ(dataset.intrinsics->width, 8);
  EXPECT_DOUBLE_EQ(ReadCamera(folder / "camera.json").fx, 7.0);

  // Without a camera only the table is written, under the name asked for.
  RenderFolderWriter plain(folder / "plain");
  plain.Add("a", pose, "");
  plain.Write(nullptr, "poses.shard-1-of-2.csv");
  EXPECT_TRUE(fs::exists(folder / "plain" / "poses.shard-1-of-2.csv"));
  EXPECT_FALSE(fs::exists(folder / "plain" / "camera.json"));
  fs::remove_all(folder);
}

}  // namespace
}  // namespace posecompass
