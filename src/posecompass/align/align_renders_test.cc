// Render folders aligned to real datasets: nearest references, the classical
// methods, and `learned` with a splat that renders the training poses.
#include "posecompass/align/align_renders.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "posecompass/align/align_test_util.h"
#include "posecompass/image/image_io.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/regressor/common/toy_scene.h"
#include "posecompass/render/renderer.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/synth/gaussian_patches.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using align_test::CastAndBlur;
using align_test::MeanAbsDifference;

// Renders written as a render folder: poses.csv (name, pose, image) + images/.
void WriteFolder(const fs::path& folder,
                 const std::vector<Pose>& poses,
                 const std::vector<Image>& images,
                 const std::string& prefix) {
  CreateDirectories(folder / "images");
  PoseTable table;
  table.extra_columns = {"image"};
  for (size_t i = 0; i < poses.size(); ++i) {
    const std::string name = fmt::format("{}-{:03d}", prefix, i);
    WritePng(folder / "images" / (name + ".png"), images[i]);
    table.Add(name, poses[i], {"images/" + name + ".png"});
  }
  WritePoseTable(folder / "poses.csv", table);
}

class AlignRendersTest : public ::testing::Test {
 protected:
  // Real training frames of the toy room with a camera's cast and blur, and
  // renders (no cast) at 20 other poses.
  void WriteToyFolders() {
    const Intrinsics camera = ToyCamera(32, 24);
    const std::vector<Pose> path = ToyTrajectory(80);
    std::vector<Pose> train, renders;
    std::vector<Image> train_images, render_images;
    for (size_t i = 0; i < path.size(); ++i) {
      const Image clean = RenderToyView(path[i], camera);
      if (i % 4 == 1) {
        renders.push_back(path[i]);
        render_images.push_back(clean);
        truth_.push_back(CastAndBlur(clean));
      } else {
        train.push_back(path[i]);
        train_images.push_back(CastAndBlur(clean));
      }
    }
    WriteFolder(dir_ / "real", train, train_images, "real");
    WriteFolder(dir_ / "renders", renders, render_images, "render");
    WriteCameraJson(dir_ / "renders" / "camera.json", camera);
  }

  // Mean L1, over the renders, between an output folder's images and truth_.
  double ErrorOf(const fs::path& folder) {
    const PoseTable table = ReadPoseTable(folder / "poses.csv");
    double sum = 0.0;
    for (size_t i = 0; i < table.size(); ++i) {
      sum += MeanAbsDifference(ReadPng(folder / table.extras[i][0]), truth_[i]);
    }
    return sum / static_cast<double>(table.size());
  }

  TempFolder temp_{"align_renders"};
  fs::path dir_ = temp_.path();
  std::vector<Image> truth_;  // what the real camera would have seen at each render pose
};

TEST_F(AlignRendersTest, ClassicalMethodsMoveRendersTowardsTheRealLook) {
  WriteToyFolders();
  const Dataset real = ReadDataset(dir_ / "real");
  AlignOptions options;
  options.method = AlignMethod::kNone;
  const AlignSummary none = AlignRenderFolder(dir_ / "renders", real, dir_ / "none", options);
  EXPECT_EQ(none.images, 20);
  const double raw = ErrorOf(dir_ / "none");
  // Measured: raw 0.090, reinhard 0.035, histogram 0.019.
  for (const AlignMethod method : {AlignMethod::kReinhard, AlignMethod::kHistogram}) {
    options.method = method;
    const fs::path out = dir_ / std::string(AlignMethodName(method));
    AlignRenderFolder(dir_ / "renders", real, out, options);
    const double error = ErrorOf(out);
    std::fprintf(stderr,
                 "%s: L1 to the real look %.4f (raw %.4f)\n",
                 AlignMethodName(method).data(),
                 error,
                 raw);
    EXPECT_LT(error, 0.6 * raw) << AlignMethodName(method) << " vs raw " << raw;
  }
  // Every output row names its nearest real frame under the hybrid distance.
  const PoseTable table = ReadPoseTable(dir_ / "reinhard" / "poses.csv");
  ASSERT_EQ(table.extra_columns, (std::vector<std::string>{"image", "reference"}));
  const double sigma_t = ComputeSigmaT(real.Poses());
  for (size_t i = 0; i < table.size(); ++i) {
    size_t best = 0;
    for (size_t j = 1; j < real.frames.size(); ++j) {
      if (HybridDistance(table.poses[i], real.frames[j].world_from_cam, sigma_t, 1.0) <
          HybridDistance(table.poses[i], real.frames[best].world_from_cam, sigma_t, 1.0)) {
        best = j;
      }
    }
    EXPECT_EQ(table.extras[i][1], real.frames[best].name) << i;
  }
  EXPECT_TRUE(fs::exists(dir_ / "reinhard" / "camera.json"));
  EXPECT_TRUE(fs::exists(dir_ / "reinhard" / "alignment.json"));
  // The output is itself a render folder.
  EXPECT_EQ(ReadDataset(dir_ / "histogram").frames.size(), 20u);
}

// A wall of coloured Gaussians 0.1 m apart on the plane z = 3 (in front of
// cameras looking +z), its colours smooth functions of the point.
GaussianScene WallScene() {
  TexturedPatch wall;
  wall.origin = Eigen::Vector3d(-3.05, -2.05, 3.0);
  wall.width = 6.0;
  wall.height = 4.0;
  wall.texture = [](const SurfacePoint& point) {
    const double x = point.p_in_scene.x(), y = point.p_in_scene.y();
    return Eigen::Vector3d(0.5 + 0.4 * std::sin(1.7 * x),
                           0.5 + 0.4 * std::sin(2.3 * y + 1.0),
                           0.5 + 0.4 * std::sin(1.1 * (x + y)));
  };
  SplatOptions splat;
  splat.spacing = 0.1;
  splat.opacity = 0.98;
  GaussianScene scene;
  AddPatchGaussians(wall, splat, &scene);
  return scene;
}

// The scene in a splat frame: p_splat = 2 R p + t (R a turn about y), and the
// file holding that splat_from_world.
GaussianScene ToSplatFrame(const GaussianScene& world, const fs::path& similarity_file) {
  const Eigen::Quaterniond rotation(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()));
  const Eigen::Vector3d translation(1.0, -0.5, 2.0);
  const double scale = 2.0;
  GaussianScene splat = world;
  for (size_t i = 0; i < world.size(); ++i) {
    const Eigen::Vector3d p(
        world.positions[3 * i], world.positions[3 * i + 1], world.positions[3 * i + 2]);
    const Eigen::Vector3d q = scale * (rotation * p) + translation;
    for (int k = 0; k < 3; ++k) {
      splat.positions[3 * i + static_cast<size_t>(k)] = static_cast<float>(q[k]);
      splat.log_scales[3 * i + static_cast<size_t>(k)] += static_cast<float>(std::log(scale));
    }
    splat.rotations[4 * i] = static_cast<float>(rotation.w());
    splat.rotations[4 * i + 1] = static_cast<float>(rotation.x());
    splat.rotations[4 * i + 2] = static_cast<float>(rotation.y());
    splat.rotations[4 * i + 3] = static_cast<float>(rotation.z());
  }
  Eigen::Matrix4d matrix = Eigen::Matrix4d::Identity();
  matrix.topLeftCorner<3, 3>() = scale * rotation.toRotationMatrix();
  matrix.topRightCorner<3, 1>() = translation;
  std::string text;
  for (int r = 0; r < 4; ++r)
    text += fmt::format("{} {} {} {}\n", matrix(r, 0), matrix(r, 1), matrix(r, 2), matrix(r, 3));
  WriteFileAtomic(similarity_file, text);
  return splat;
}

TEST_F(AlignRendersTest, LearnedRendersTheTrainingPosesAndLowersTheError) {
  // The "real" images come from the scene in world coordinates; `learned`
  // renders the splat stored in its own frame through --splat-from-world.
  const GaussianScene scene = WallScene();
  CreateDirectories(dir_);
  WritePly(dir_ / "wall.ply", ToSplatFrame(scene, dir_ / "splat_from_world.txt"));
  const Intrinsics camera{40.0, 40.0, 24.0, 18.0, 48, 36};
  const PreparedScene prepared(scene);
  RenderOptions render_options;
  render_options.threads = 1;
  Renderer renderer(render_options);
  std::vector<Pose> train, renders;
  std::vector<Image> train_images, render_images;
  for (int i = 0; i < 60; ++i) {
    Pose pose;
    pose.translation = Eigen::Vector3d(
        0.6 * std::sin(0.21 * i), 0.3 * std::sin(0.13 * i), 0.2 * std::cos(0.17 * i));
    pose.rotation =
        Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * std::sin(0.3 * i), Eigen::Vector3d::UnitY()));
    Image clean = renderer.Render(prepared, pose, camera).rgb;
    for (float& v : clean.data) v = std::clamp(v, 0.0f, 1.0f);
    if (i % 5 == 2) {
      renders.push_back(pose);
      render_images.push_back(clean);
      truth_.push_back(CastAndBlur(clean));
    } else {
      train.push_back(pose);
      train_images.push_back(CastAndBlur(clean));
    }
  }
  WriteFolder(dir_ / "real", train, train_images, "real");
  WriteCameraJson(dir_ / "real" / "camera.json", camera);
  WriteFolder(dir_ / "renders", renders, render_images, "render");

  AlignOptions options;
  options.method = AlignMethod::kLearned;
  options.splat = dir_ / "wall.ply";
  options.splat_from_world = dir_ / "splat_from_world.txt";
  options.camera = dir_ / "real" / "camera.json";
  options.learned.steps = 150;
  options.learned.crop = 32;
  options.learned.threads = 1;
  const Dataset real = ReadDataset(dir_ / "real");
  const AlignSummary summary = AlignRenderFolder(dir_ / "renders", real, dir_ / "learned", options);
  ASSERT_TRUE(summary.learned.has_value());
  EXPECT_EQ(summary.learned->train_pairs + summary.learned->heldout_pairs, 48);
  EXPECT_LT(summary.learned->heldout_after.l1, 0.6 * summary.learned->heldout_before.l1);
  options.method = AlignMethod::kNone;
  AlignRenderFolder(dir_ / "renders", real, dir_ / "none", options);
  EXPECT_LT(ErrorOf(dir_ / "learned"), 0.6 * ErrorOf(dir_ / "none"));
}

TEST_F(AlignRendersTest, MissingInputsAreInputErrors) {
  WriteToyFolders();
  const Dataset real = ReadDataset(dir_ / "real");
  AlignOptions options;
  options.method = AlignMethod::kModel;
  EXPECT_THROW(AlignRenderFolder(dir_ / "renders", real, dir_ / "out", options), InputError);
  options.method = AlignMethod::kLearned;
  EXPECT_THROW(AlignRenderFolder(dir_ / "renders", real, dir_ / "out", options), InputError);
  options.method = AlignMethod::kReinhard;
  EXPECT_THROW(AlignRenderFolder(dir_ / "renders", real, dir_ / "renders", options), InputError);
  // Break the real image that the first render is aligned to.
  AlignRenderFolder(dir_ / "renders", real, dir_ / "first", options);
  const std::string reference = ReadPoseTable(dir_ / "first" / "poses.csv").extras[0][1];
  WriteFileAtomic(dir_ / "real" / "images" / (reference + ".png"), "broken");
  try {
    AlignRenderFolder(dir_ / "renders", real, dir_ / "out", options);
    FAIL() << "a broken real image went unnoticed";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(reference + ".png"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ParseAlignMethod("difix"), InputError);
}

}  // namespace
}  // namespace posecompass
