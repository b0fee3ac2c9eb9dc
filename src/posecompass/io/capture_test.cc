// Captures without a split of their own (COLMAP, transforms.json, a lone
// transforms_train.json): the --test-every split, the errors of an empty
// split, a folder holding several models, and the same frames read from any
// working folder. The real captures (../shared/data/captures) are skipped
// where absent.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "posecompass/io/colmap_points.h"
#include "posecompass/io/dataset.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

const fs::path kCaptures = fs::path(POSECOMPASS_SHARED_DATA) / "captures";

DatasetOptions SplitOptions(Split split, int test_every = DatasetOptions::kDefaultTestEvery) {
  DatasetOptions options;
  options.split = split;
  options.test_every = test_every;
  return options;
}

std::vector<std::string> SplitNames(const fs::path& path, const DatasetOptions& options) {
  return ReadDataset(path, options).Names();
}

std::string ReadError(const fs::path& path, const DatasetOptions& options) {
  try {
    ReadDataset(path, options);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

void WriteWithFolder(const fs::path& path, const std::string& text) {
  CreateDirectories(path.parent_path());
  WriteFileAtomic(path, text);
}

// `count` frames named 0.png, 1.png, ... (identity rotations, x = index).
std::string NumberedTransformsJson(int count) {
  std::string frames;
  for (int i = 0; i < count; ++i) {
    frames += fmt::format(R"({}{{"file_path": "images/{}.png", "transform_matrix":
        [[1,0,0,{}],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}})",
                          i == 0 ? "" : ",",
                          i,
                          i);
  }
  return R"({"w": 64, "h": 48, "fl_x": 50, "frames": [)" + frames + "]}";
}

// A COLMAP text model of `count` images named 0.png, 1.png, ...
void WriteColmapText(const fs::path& folder, int count) {
  std::string images;
  for (int i = 0; i < count; ++i)
    images += fmt::format("{} 1 0 0 0 {} 0 0 1 {}.png\n\n", i + 1, i, i);
  WriteWithFolder(folder / "images.txt", images);
  WriteWithFolder(folder / "cameras.txt", "1 PINHOLE 64 48 50 50 32 24\n");
}

std::vector<std::string> Numbered(std::initializer_list<int> indices, const char* prefix = "") {
  std::vector<std::string> names;
  for (const int i : indices) names.push_back(fmt::format("{}{}.png", prefix, i));
  return names;
}

class CaptureTest : public ::testing::Test {
 protected:
  TempFolder temp_{"capture"};
  fs::path dir_ = temp_.path();
};

TEST_F(CaptureTest, TestEverySplitsColmapModels) {
  WriteColmapText(dir_ / "colmap", 10);
  const fs::path model = dir_ / "colmap";
  EXPECT_EQ(SplitNames(model, SplitOptions(Split::kTest)), Numbered({0, 8}));
  EXPECT_EQ(SplitNames(model, SplitOptions(Split::kTest, 3)), Numbered({0, 3, 6, 9}));
  EXPECT_EQ(SplitNames(model, SplitOptions(Split::kTrain, 3)), Numbered({1, 2, 4, 5, 7, 8}));
  EXPECT_EQ(ReadDataset(model, SplitOptions(Split::kTrain, 3)).test_every, 3);
  EXPECT_EQ(SplitNames(model, SplitOptions(Split::kTest, 2)), Numbered({0, 2, 4, 6, 8}));
}

TEST_F(CaptureTest, TransformsTrainWithoutATestFileIsSplitLikeTransformsJson) {
  WriteWithFolder(dir_ / "lone" / "transforms_train.json", NumberedTransformsJson(10));
  EXPECT_EQ(SplitNames(dir_ / "lone", SplitOptions(Split::kTest)), Numbered({0, 8}, "images/"));
  EXPECT_EQ(SplitNames(dir_ / "lone", SplitOptions(Split::kTest, 4)),
            Numbered({0, 4, 8}, "images/"));
  EXPECT_EQ(SplitNames(dir_ / "lone", SplitOptions(Split::kTrain, 4)),
            Numbered({1, 2, 3, 5, 6, 7, 9}, "images/"));
  // The file itself, as the folder.
  EXPECT_EQ(SplitNames(dir_ / "lone" / "transforms_train.json", SplitOptions(Split::kTrain, 4)),
            Numbered({1, 2, 3, 5, 6, 7, 9}, "images/"));
  // A lone transforms.json: the same.
  WriteWithFolder(dir_ / "one" / "transforms.json", NumberedTransformsJson(10));
  EXPECT_EQ(SplitNames(dir_ / "one", SplitOptions(Split::kTest, 5)), Numbered({0, 5}, "images/"));
  EXPECT_EQ(SplitNames(dir_ / "one" / "transforms.json", SplitOptions(Split::kTest, 5)),
            Numbered({0, 5}, "images/"));
  // With a transforms_test.json beside it, the files are the split and
  // --test-every does not apply.
  WriteWithFolder(dir_ / "split" / "transforms_train.json", NumberedTransformsJson(10));
  WriteWithFolder(dir_ / "split" / "transforms_test.json", NumberedTransformsJson(2));
  for (const int n : {2, 8}) {
    const Dataset train = ReadDataset(dir_ / "split", SplitOptions(Split::kTrain, n));
    EXPECT_EQ(train.frames.size(), 10u);
    EXPECT_EQ(train.test_every, 0);
    EXPECT_EQ(SplitNames(dir_ / "split", SplitOptions(Split::kTest, n)),
              Numbered({0, 1}, "images/"));
  }
}

TEST_F(CaptureTest, TestEveryBelowTwoIsAnError) {
  WriteColmapText(dir_, 4);
  for (const int n : {1, 0, -3}) {
    EXPECT_EQ(ReadError(dir_, SplitOptions(Split::kTrain, n)),
              fmt::format("--test-every {}: expected N >= 2 (every Nth frame is test, the rest "
                          "training)",
                          n));
  }
}

TEST_F(CaptureTest, EmptySplitsNameTheirCauseAndTheFlag) {
  WriteColmapText(dir_ / "one", 1);
  EXPECT_EQ(ReadError(dir_ / "one", SplitOptions(Split::kTrain)),
            (dir_ / "one").string() +
                ": the train split holds no frames (1 frame in all, and index 0 is test whatever "
                "--test-every N is; a training split needs at least 2 frames)");
  WriteColmapText(dir_ / "none", 0);
  EXPECT_EQ(
      ReadError(dir_ / "none", SplitOptions(Split::kTest)),
      (dir_ / "none").string() + ": the test split holds no frames (the capture lists no frames)");
  WriteWithFolder(dir_ / "nerf" / "transforms_train.json", NumberedTransformsJson(3));
  WriteWithFolder(dir_ / "nerf" / "transforms_test.json", R"({"frames": []})");
  EXPECT_EQ(ReadError(dir_ / "nerf", SplitOptions(Split::kTest)),
            (dir_ / "nerf").string() +
                ": the test split holds no frames (its transforms_test.json lists no frames; "
                "--test-every applies only without a transforms_test.json)");
}

// room/ holds a COLMAP binary model with points (sparse/0), the same model
// as text (text/) and colmap2nerf's transforms.json of it.
TEST(CaptureRoom, DetectionReadsTheColmapModelWithItsPointsAndFormatOverridesIt) {
  const fs::path room = kCaptures / "room";
  if (!fs::is_directory(room / "sparse" / "0") || !fs::is_regular_file(room / "transforms.json")) {
    GTEST_SKIP() << room << " is absent (../shared/data: see its README)";
  }
  EXPECT_EQ(DetectDatasetFormat(room), DatasetFormat::kColmap);
  const Dataset detected = ReadDataset(room);
  EXPECT_EQ(detected.format, DatasetFormat::kColmap);
  EXPECT_EQ(detected.root, room / "sparse" / "0");
  EXPECT_EQ(ReadColmapSparsePoints(detected.root).size(), 5740u);
  // 35 frames: indices 0, 8, 16, 24, 32 are test.
  EXPECT_EQ(detected.frames.size(), 30u);
  EXPECT_EQ(ReadDataset(room, SplitOptions(Split::kTest)).frames.size(), 5u);
  DatasetOptions colmap = SplitOptions(Split::kTrain);
  colmap.format = DatasetFormat::kColmap;
  EXPECT_EQ(ReadDataset(room, colmap).Names(), detected.Names());
  // --format nerf: the transforms.json beside it, split the same way.
  DatasetOptions nerf = SplitOptions(Split::kTest, 4);
  nerf.format = DatasetFormat::kNerf;
  const Dataset json = ReadDataset(room, nerf);
  EXPECT_EQ(json.format, DatasetFormat::kNerf);
  EXPECT_EQ(json.frames.size(), 9u);
  EXPECT_EQ(json.frames[0].name, "./images/0017.jpg");
  // The text model is read from its own folder.
  EXPECT_EQ(ReadDataset(room / "text").Names(), detected.Names());
  // A format the folder does not hold.
  DatasetOptions seven = SplitOptions(Split::kTrain);
  seven.format = DatasetFormat::kSevenScenes;
  EXPECT_NE(ReadError(room, seven).find("TrainSplit.txt"), std::string::npos)
      << ReadError(room, seven);
}

// gum/ is a phone capture with a transforms_train.json and no test file.
TEST(CaptureGum, TransformsTrainAloneIsSplitEveryNthFrame) {
  const fs::path gum = kCaptures / "gum";
  if (!fs::is_regular_file(gum / "transforms_train.json")) {
    GTEST_SKIP() << gum << " is absent (../shared/data: see its README)";
  }
  const Dataset train = ReadDataset(gum);
  const Dataset test = ReadDataset(gum, SplitOptions(Split::kTest));
  EXPECT_EQ(train.frames.size(), 430u);
  EXPECT_EQ(test.frames.size(), 62u);  // indices 0, 8, ..., 488 of 492
  // File order, not name order: the file starts 0002, 0003, 0001.
  EXPECT_EQ(test.frames[0].name, "./train/0002.jpg");
  EXPECT_EQ(train.frames[0].name, "./train/0003.jpg");
  EXPECT_EQ(ReadDataset(gum, SplitOptions(Split::kTest, 4)).frames.size(), 123u);
  EXPECT_TRUE(fs::is_regular_file(test.frames[0].image_path));
}

// The formats with splits of their own keep them whatever --test-every is.
TEST(CaptureOwnSplits, SevenScenesAndCambridgeIgnoreTestEvery) {
  const fs::path data = POSECOMPASS_SHARED_DATA;
  const fs::path heads = data / "7scenes" / "heads";
  const fs::path shop = data / "cambridge" / "ShopFacade";
  if (!fs::is_directory(heads) || !fs::is_directory(shop)) {
    GTEST_SKIP() << data << " is absent (../shared/data: see its README)";
  }
  for (const fs::path& root : {heads, shop}) {
    for (const Split split : {Split::kTrain, Split::kTest}) {
      const Dataset default_split = ReadDataset(root, SplitOptions(split));
      const Dataset every_third = ReadDataset(root, SplitOptions(split, 3));
      EXPECT_EQ(every_third.Names(), default_split.Names()) << root;
      EXPECT_EQ(every_third.test_every, 0);
    }
  }
  EXPECT_EQ(ReadDataset(shop, SplitOptions(Split::kTest, 3)).frames.size(), 103u);
}

// Every model of the real captures, read from a path relative to another
// working folder and from an absolute path: the same frames, and image paths
// that name the same files.
TEST(CaptureAnyWorkingFolder, RelativeAndAbsolutePathsReadTheSameFrames) {
  if (!fs::is_directory(kCaptures / "room") || !fs::is_directory(kCaptures / "gum")) {
    GTEST_SKIP() << kCaptures << " is absent (../shared/data: see its README)";
  }
  const TempFolder temp("capture_cwd");
  const fs::path elsewhere = temp / "elsewhere";
  CreateDirectories(elsewhere);
  for (const fs::path& model : {kCaptures / "room",
                                kCaptures / "room" / "text",
                                kCaptures / "room" / "transforms.json",
                                kCaptures / "gum"}) {
    for (const Split split : {Split::kTrain, Split::kTest}) {
      const fs::path absolute = fs::absolute(model);
      const Dataset expected = ReadDataset(absolute, SplitOptions(split, 5));
      WorkingFolder here(elsewhere);
      const fs::path relative = fs::relative(absolute, elsewhere);
      ASSERT_TRUE(relative.is_relative()) << relative;
      for (const fs::path& path : {relative, absolute}) {
        const Dataset read = ReadDataset(path, SplitOptions(split, 5));
        ASSERT_EQ(read.Names(), expected.Names()) << path;
        EXPECT_EQ(read.format, expected.format);
        ASSERT_TRUE(read.intrinsics && expected.intrinsics);
        EXPECT_EQ(read.intrinsics->fx, expected.intrinsics->fx);
        for (size_t i = 0; i < read.frames.size(); ++i) {
          const Frame& a = read.frames[i];
          const Frame& b = expected.frames[i];
          EXPECT_TRUE(a.world_from_cam.rotation.coeffs() == b.world_from_cam.rotation.coeffs());
          EXPECT_TRUE(a.world_from_cam.translation == b.world_from_cam.translation);
          // From here, the image path names the file the absolute read names.
          EXPECT_EQ(fs::weakly_canonical(a.image_path), fs::weakly_canonical(b.image_path))
              << path << " " << a.name;
        }
        EXPECT_TRUE(fs::is_regular_file(read.frames.front().image_path)) << path;
      }
    }
  }
}

}  // namespace
}  // namespace posecompass
