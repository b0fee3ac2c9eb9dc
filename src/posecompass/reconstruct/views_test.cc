// The initial points of a COLMAP dataset: points3D.txt or points3D.bin.
#include "posecompass/reconstruct/views.h"

#include <gtest/gtest.h>

#include <string>

#include "posecompass/io/colmap_test_util.h"
#include "posecompass/io/dataset.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

TEST(ColmapInitialPoints, TextAndBinaryModelsGiveTheSamePoints) {
  const TempFolder temp("colmap_points");
  const testing::ColmapModelRecords model = testing::SmallColmapModel(6);
  CreateDirectories(temp / "text");
  CreateDirectories(temp / "bin");
  WriteFileAtomic(temp / "text" / "cameras.txt", testing::ColmapCamerasText(model.cameras));
  WriteFileAtomic(temp / "text" / "images.txt", testing::ColmapImagesText(model.images));
  WriteFileAtomic(temp / "text" / "points3D.txt", testing::ColmapPointsText(model.points));
  WriteFileAtomic(temp / "bin" / "cameras.bin", testing::ColmapCamerasBinary(model.cameras));
  WriteFileAtomic(temp / "bin" / "images.bin", testing::ColmapImagesBinary(model.images));
  WriteFileAtomic(temp / "bin" / "points3D.bin", testing::ColmapPointsBinary(model.points));
  const Dataset text = ReadDataset(temp / "text");
  const Dataset binary = ReadDataset(temp / "bin");
  const InitialPoints from_text = ReadColmapPoints(text);
  const InitialPoints from_binary = ReadColmapPoints(binary);
  ASSERT_EQ(from_binary.size(), model.points.size());
  EXPECT_EQ(from_binary.positions, from_text.positions);
  EXPECT_EQ(from_binary.colors, from_text.colors);
  EXPECT_EQ(from_binary.positions[3], static_cast<float>(model.points[1].position[0]));
  EXPECT_EQ(from_binary.colors[3], static_cast<float>(50 / 255.0));

  TrainingViews views;
  views.poses = binary.Poses();
  std::string description;
  InitOptions options;
  options.mode = InitMode::kPoints;
  EXPECT_EQ(ChooseInitialPoints(binary, views, options, &description).size(), 5u);
  EXPECT_EQ(description,
            "points: 5 COLMAP points from " + (temp / "bin" / "points3D.bin").string());
  fs::remove(temp / "bin" / "points3D.bin");
  try {
    ChooseInitialPoints(binary, views, options, &description);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--init points needs COLMAP's points3D.txt"),
              std::string::npos);
  }
}

}  // namespace
}  // namespace posecompass
