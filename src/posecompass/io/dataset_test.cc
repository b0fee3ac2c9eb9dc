#include "posecompass/io/dataset.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/numbers.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

const fs::path kSharedData = POSECOMPASS_SHARED_DATA;

Pose RandomPose(std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  Pose pose;
  pose.rotation =
      Eigen::Quaterniond(normal(rng), normal(rng), normal(rng), normal(rng)).normalized();
  pose.translation = Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
  return pose;
}

double PoseError(const Pose& a, const Pose& b) {
  const double dq = std::min((a.rotation.coeffs() - b.rotation.coeffs()).norm(),
                             (a.rotation.coeffs() + b.rotation.coeffs()).norm());
  return (a.translation - b.translation).norm() + dq;
}

std::string MatrixText(const Eigen::Matrix4d& m, const char* separator) {
  std::string text;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) text += FormatDouble(m(r, c)) + separator;
    text += "\n";
  }
  return text;
}

class DatasetTest : public ::testing::Test {
 protected:
  void Write(const fs::path& relative, const std::string& text) {
    fs::create_directories((dir_ / relative).parent_path());
    WriteFileAtomic(dir_ / relative, text);
  }
  std::string ErrorOf(const fs::path& path, Split split = Split::kTrain) {
    try {
      ReadDataset(path, {DatasetFormat::kAuto, split});
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  TempFolder temp_{"dataset"};
  fs::path dir_ = temp_.path();
  std::mt19937_64 rng_{5};
};

TEST_F(DatasetTest, SevenScenes) {
  std::vector<Pose> poses;
  Write("TrainSplit.txt", "sequence2\nsequence1\n");
  Write("TestSplit.txt", "sequence3\n");
  for (int seq : {1, 2, 3}) {
    for (int f : {1, 0, 2}) {  // written out of order; read ascending
      const Pose pose = RandomPose(rng_);
      Write(fmt::format("seq-{:02d}/frame-{:06d}.pose.txt", seq, f),
            MatrixText(pose.ToMatrix(), "\t"));
      if (seq != 3) poses.push_back(pose);
    }
  }
  const Dataset train = ReadDataset(dir_);
  EXPECT_EQ(train.format, DatasetFormat::kSevenScenes);
  ASSERT_EQ(train.frames.size(), 6u);
  EXPECT_EQ(train.frames[0].name, "seq-02/frame-000000.color.png");
  EXPECT_EQ(train.frames[2].name, "seq-02/frame-000002.color.png");
  EXPECT_EQ(train.frames[3].name, "seq-01/frame-000000.color.png");
  EXPECT_EQ(train.frames[0].image_path, dir_ / "seq-02/frame-000000.color.png");
  // Sequence 2's frames were written in order 1, 0, 2 (poses[3..5]).
  EXPECT_LT(PoseError(train.frames[0].world_from_cam, poses[4]), 1e-12);
  EXPECT_LT(PoseError(train.frames[1].world_from_cam, poses[3]), 1e-12);
  ASSERT_TRUE(train.intrinsics.has_value());
  EXPECT_EQ(train.intrinsics->fx, 525.0);
  EXPECT_EQ(ReadDataset(dir_, {DatasetFormat::kAuto, Split::kTest}).frames.size(), 3u);

  Write("seq-01/frame-000001.pose.txt", "1 0 0 0\n0 1 0 0\n0 0 1\n0 0 0 1\n");
  EXPECT_NE(ErrorOf(dir_).find("frame-000001.pose.txt:3: expected 4 numbers, found 3"),
            std::string::npos);
  Write("seq-01/frame-000001.pose.txt", "1 0.1 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  EXPECT_NE(ErrorOf(dir_).find("not orthonormal"), std::string::npos);
  Write("seq-01/frame-000001.pose.txt", "1 0 0 nan\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  EXPECT_NE(ErrorOf(dir_).find("frame-000001.pose.txt:1"), std::string::npos);
  Write("TrainSplit.txt", "sequence9\n");
  EXPECT_NE(ErrorOf(dir_).find("seq-09 is missing"), std::string::npos);
}

TEST_F(DatasetTest, CambridgeQuaternionIsWorldToCamera) {
  const Pose pose = RandomPose(rng_);
  const Eigen::Quaterniond q = pose.rotation.conjugate();  // stored: cam_from_world rotation
  Write("dataset_train.txt",
        fmt::format("Visual Landmark Dataset V1\nImageFile, Camera Position [X Y Z W P Q R]\n\n"
                    "seq1/frame00001.png {} {} {} {} {} {} {}\t\n",
                    pose.translation.x(),
                    pose.translation.y(),
                    pose.translation.z(),
                    q.w(),
                    q.x(),
                    q.y(),
                    q.z()));
  const Dataset dataset = ReadDataset(dir_);
  EXPECT_EQ(dataset.format, DatasetFormat::kCambridge);
  ASSERT_EQ(dataset.frames.size(), 1u);
  EXPECT_EQ(dataset.frames[0].name, "seq1/frame00001.png");
  EXPECT_LT(PoseError(dataset.frames[0].world_from_cam, pose), 1e-9);
  EXPECT_FALSE(dataset.intrinsics.has_value());
  Write("dataset_train.txt", "a\nb\n\nseq1/frame00001.png 1 2 3 1 0 0\n");
  EXPECT_NE(ErrorOf(dir_).find("dataset_train.txt:4"), std::string::npos);
  Write("dataset_train.txt", "a\nb\n\nseq1/frame00001.png 1 2 3 1 0 0 0.5\n");
  EXPECT_NE(ErrorOf(dir_).find("norm"), std::string::npos);
}

TEST_F(DatasetTest, ColmapInvertsAndSplitsEveryEighth) {
  std::vector<Pose> poses;
  std::string images = "# comment\n";
  for (int i = 0; i < 17; ++i) {
    const Pose pose = RandomPose(rng_);
    poses.push_back(pose);
    const Pose cam_from_world = pose.Inverse();
    const auto& q = cam_from_world.rotation;
    const auto& t = cam_from_world.translation;
    images += fmt::format("{} {} {} {} {} {} {} {} 1 img {:03d}.jpg\n1.0 2.0 -1\n",
                          i + 1,
                          q.w(),
                          q.x(),
                          q.y(),
                          q.z(),
                          t.x(),
                          t.y(),
                          t.z(),
                          i);
  }
  Write("sparse/0/images.txt", images);
  Write("sparse/0/cameras.txt", "# cams\n1 SIMPLE_RADIAL 640 480 500 320 240 0.01\n");
  fs::create_directories(dir_ / "images");
  const Dataset train = ReadDataset(dir_);
  EXPECT_EQ(train.format, DatasetFormat::kColmap);
  ASSERT_EQ(train.frames.size(), 14u);  // 17 frames, indices 0, 8, 16 are test
  EXPECT_EQ(train.frames[0].name, "img 001.jpg");
  EXPECT_EQ(train.frames[0].image_path, dir_ / "images" / "img 001.jpg");
  EXPECT_LT(PoseError(train.frames[0].world_from_cam, poses[1]), 1e-9);
  ASSERT_TRUE(train.intrinsics.has_value());
  EXPECT_EQ(train.intrinsics->fx, 500.0);
  EXPECT_EQ(train.intrinsics->cy, 240.0);
  const Dataset test = ReadDataset(dir_, {DatasetFormat::kAuto, Split::kTest});
  ASSERT_EQ(test.frames.size(), 3u);
  EXPECT_EQ(test.frames[1].name, "img 008.jpg");
  Write("sparse/0/cameras.txt", "1 PINHOLE 640 480 500 500 320\n");
  EXPECT_NE(ErrorOf(dir_).find("cameras.txt:1"), std::string::npos);
}

TEST_F(DatasetTest, ColmapNameIsTheTenthField) {
  // The NAME "1" also appears earlier in the line (IMAGE_ID, QW, CAMERA_ID).
  Write("images.txt", "1 1 0 0 0 0 0 0 1 1\n\n2 1 0 0 0 0 0 0 1 0 0\n\n");
  Write("cameras.txt", "1 PINHOLE 640 480 500 500 320 240\n");
  const Dataset test = ReadDataset(dir_, {DatasetFormat::kAuto, Split::kTest});
  ASSERT_EQ(test.frames.size(), 1u);
  EXPECT_EQ(test.frames[0].name, "1");
  const Dataset train = ReadDataset(dir_);
  ASSERT_EQ(train.frames.size(), 1u);
  EXPECT_EQ(train.frames[0].name, "0 0");
}

TEST_F(DatasetTest, ImageSizesBeyondIntAreErrors) {
  Write("images.txt", "1 1 0 0 0 0 0 0 1 a.png\n\n");
  Write("cameras.txt", "1 PINHOLE 1e10 480 500 500 320 240\n");
  EXPECT_NE(ErrorOf(dir_).find("cameras.txt:1: image size 10000000000 is out of range"),
            std::string::npos);
  Write("camera.json", R"({"width": 640, "height": -3e9, "fx": 1, "fy": 1, "cx": 0, "cy": 0})");
  try {
    ReadCamera(dir_ / "camera.json");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("image size -3000000000 is out of range"),
              std::string::npos);
  }
}

TEST_F(DatasetTest, NerfFlipsYAndZ) {
  // A camera at (0,0,2) looking at the origin along -z in OpenGL axes.
  Write("transforms_train.json",
        R"({"camera_angle_x": 1.0, "w": 100, "h": 80, "frames": [
           {"file_path": "./train/r_0", "transform_matrix":
             [[1,0,0,0],[0,1,0,0],[0,0,1,2],[0,0,0,1]]}]})");
  Write("transforms_test.json", R"({"frames": []})");
  const Dataset dataset = ReadDataset(dir_);
  EXPECT_EQ(dataset.format, DatasetFormat::kNerf);
  ASSERT_EQ(dataset.frames.size(), 1u);
  EXPECT_EQ(dataset.frames[0].name, "./train/r_0");
  const Pose& pose = dataset.frames[0].world_from_cam;
  EXPECT_LT((pose.rotation * Eigen::Vector3d::UnitZ() - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);
  EXPECT_LT((pose.rotation * Eigen::Vector3d::UnitY() - Eigen::Vector3d(0, -1, 0)).norm(), 1e-12);
  EXPECT_EQ(pose.translation, Eigen::Vector3d(0, 0, 2));
  ASSERT_TRUE(dataset.intrinsics.has_value());
  EXPECT_NEAR(dataset.intrinsics->fx, 50.0 / std::tan(0.5), 1e-9);
  EXPECT_NE(ErrorOf(dir_, Split::kTest).find("holds no frames"), std::string::npos);
  Write("transforms_train.json",
        R"({"frames": [{"file_path": "a", "transform_matrix": [[1,0]]}]})");
  EXPECT_NE(ErrorOf(dir_).find("frames[0]"), std::string::npos);
}

TEST_F(DatasetTest, PoseCsvAndCameraJson) {
  Write("poses.csv", "name,tx,ty,tz,qw,qx,qy,qz,image\nv0,1,2,3,1,0,0,0,v0.png\n");
  WriteCameraJson(dir_ / "camera.json", Intrinsics{100, 110, 50, 40, 100, 80});
  const Dataset dataset = ReadDataset(dir_);
  EXPECT_EQ(dataset.format, DatasetFormat::kPoseCsv);
  EXPECT_EQ(dataset.frames[0].image_path, dir_ / "v0.png");
  const Intrinsics camera = ReadCamera(dir_ / "camera.json");
  EXPECT_EQ(camera.fy, 110.0);
  EXPECT_EQ(camera.height, 80);
  EXPECT_EQ(ReadCamera(dir_).fx, 100.0);
  Write("bad.json", R"({"width": 10})");
  EXPECT_THROW(ReadCamera(dir_ / "bad.json"), InputError);
  EXPECT_THROW(ReadDataset(dir_ / "nothing-here"), InputError);
  EXPECT_THROW(ParseDatasetFormat("kitti"), InputError);
}

TEST(RealData, SevenScenesHeads) {
  const fs::path root = kSharedData / "7scenes" / "heads";
  if (!fs::exists(root)) GTEST_SKIP() << "shared data absent: " << root;
  const Dataset train = ReadDataset(root);
  const Dataset test = ReadDataset(root, {DatasetFormat::kAuto, Split::kTest});
  ASSERT_EQ(train.frames.size(), 1000u);
  ASSERT_EQ(test.frames.size(), 1000u);
  EXPECT_EQ(train.frames.front().name, "seq-02/frame-000000.color.png");
  EXPECT_EQ(train.frames.back().name, "seq-02/frame-000999.color.png");
  EXPECT_EQ(test.frames.front().name, "seq-01/frame-000000.color.png");
  // The translations are camera centres. Read the other way (a cam_from_world
  // translation, centre = -R^T t), hand jitter in rotation would leak into the
  // path: the centres' path is markedly shorter than that alternative.
  double path = 0.0;
  double alternative_path = 0.0;
  for (size_t i = 1; i < train.frames.size(); ++i) {
    const Pose& a = train.frames[i - 1].world_from_cam;
    const Pose& b = train.frames[i].world_from_cam;
    path += (b.translation - a.translation).norm();
    alternative_path +=
        ((b.rotation.conjugate() * b.translation) - (a.rotation.conjugate() * a.translation))
            .norm();
  }
  EXPECT_LT(path, 0.9 * alternative_path);
  // The camera is upright: image-down (camera +y) is roughly world +y here.
  int upright = 0;
  for (const Frame& frame : train.frames) {
    if ((frame.world_from_cam.rotation * Eigen::Vector3d::UnitY()).y() > 0.5) ++upright;
  }
  EXPECT_GT(upright, 950);
  // Consecutive frames (30 Hz) move the centre by millimetres to centimetres.
  for (size_t i = 1; i < train.frames.size(); ++i) {
    EXPECT_LT((train.frames[i].world_from_cam.translation -
               train.frames[i - 1].world_from_cam.translation)
                  .norm(),
              0.1);
  }
}

TEST(RealData, CambridgeShopFacadeIsUpright) {
  const fs::path root = kSharedData / "cambridge" / "ShopFacade";
  if (!fs::exists(root)) GTEST_SKIP() << "shared data absent: " << root;
  const Dataset train = ReadDataset(root);
  const Dataset test = ReadDataset(root, {DatasetFormat::kAuto, Split::kTest});
  ASSERT_EQ(train.frames.size(), 231u);
  ASSERT_EQ(test.frames.size(), 103u);
  EXPECT_EQ(train.frames.front().name, "seq2/frame00001.png");
  std::vector<std::string> not_upright;
  for (const Dataset* dataset : {&train, &test}) {
    for (const Frame& frame : dataset->frames) {
      // The image-down axis (camera +y) in world coordinates points along world -Z.
      const Eigen::Vector3d down = frame.world_from_cam.rotation * Eigen::Vector3d::UnitY();
      if (down.z() > -0.9) not_upright.push_back(frame.name);
    }
  }
  const size_t total = train.frames.size() + test.frames.size();
  EXPECT_LE(not_upright.size(), total / 100);
  EXPECT_EQ(not_upright, (std::vector<std::string>{"seq2/frame00036.png", "seq2/frame00043.png"}));
}

}  // namespace
}  // namespace posecompass
