// train -> predict -> eval, finetune with synthetic folders, out-of-fold
// predictions, and how the regressor commands reject bad input; run in-process
// on the toy room at 32x24 pixels.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>

#include "posecompass/cli/cli_test_fixture.h"
#include "posecompass/cli/regressor_flags.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/regressor/any_regressor.h"
#include "posecompass/regressor/common/dataset_images.h"
#include "posecompass/regressor/common/toy_scene.h"
#include "posecompass/regressor/image/pose_regressor.h"
#include "posecompass/regressor/map_relative/map_regressor.h"
#include "posecompass/regressor/map_relative/map_test_util.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/synth/gaussian_patches.h"
#include "posecompass/util/files.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

class RegressorCommandsTest : public CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    ToySceneOptions options;
    options.frames = 80;
    options.width = 32;
    options.height = 24;
    WriteToyDataset(dir_ / "room", options);  // room/train: 60 frames, room/test: 20
  }

  // A textured wall splat in front of the toy room's cameras: depth for the
  // map-relative kind's coordinate targets.
  void WriteWallSplat(const std::string& file) {
    GaussianScene wall;
    TexturedPatch patch;
    patch.origin = Eigen::Vector3d(-8.0, -6.0, 5.0);
    patch.width = 16.0;
    patch.height = 12.0;
    patch.texture = NoiseTexture(Eigen::Vector3f(0.8f, 0.7f, 0.6f), 0.3, 1);
    SplatOptions spacing;
    spacing.spacing = 0.25;
    AddPatchGaussians(patch, spacing, &wall);
    WritePly(dir_ / file, wall);
  }

  // A quick training run into `model`.
  void Train(const std::string& model) {
    ASSERT_EQ(Run({"train",
                   "--data",
                   Path("room/train"),
                   "--input-size",
                   "32x24",
                   "--epochs",
                   "2",
                   "--threads",
                   "1",
                   "--out",
                   Path(model)}),
              0)
        << stderr_;
  }
};

// `train --regressor map-relative` starts from the scene-coordinate network's
// defaults (the ones run uses); flags the user gives still win.
TEST(TrainingFlagsTest, ResolveKeepsGivenFlagsOverTheKindsDefaults) {
  const TrainOptions coordinate = CoordinateTrainingDefaults();
  const auto parse = [](const std::vector<std::string>& arguments) {
    CLI::App app;
    TrainingFlags flags;
    flags.Add(&app, TrainOptions{});
    std::vector<std::string> reversed(arguments.rbegin(), arguments.rend());
    app.parse(reversed);
    return flags.Resolve(CoordinateTrainingDefaults());
  };
  const TrainOptions untouched = parse({});
  EXPECT_EQ(untouched.epochs, coordinate.epochs);
  EXPECT_EQ(untouched.batch_size, coordinate.batch_size);
  EXPECT_EQ(untouched.learning_rate, coordinate.learning_rate);
  EXPECT_EQ(untouched.augment, coordinate.augment);
  EXPECT_NE(coordinate.batch_size, TrainOptions{}.batch_size);  // else the test shows nothing
  const TrainOptions given = parse({"--batch-size", "32", "--seed", "7", "--threads", "1"});
  EXPECT_EQ(given.batch_size, 32);
  EXPECT_EQ(given.epochs, coordinate.epochs);
  EXPECT_EQ(given.seed, 7u);
  EXPECT_EQ(given.threads, 1);
}

TEST_F(RegressorCommandsTest, TrainPredictEval) {
  Train("model.pt");
  ASSERT_EQ(Run({"predict",
                 "--model",
                 Path("model.pt"),
                 "--data",
                 Path("room/test"),
                 "--threads",
                 "1",
                 "--out",
                 Path("pred.csv")}),
            0)
      << stderr_;
  const PoseTable predictions = ReadPoseTable(Path("pred.csv"));
  const PoseTable truth = ReadPoseTable(Path("room/test/poses.csv"));
  ASSERT_EQ(predictions.size(), truth.size());
  EXPECT_EQ(predictions.names, truth.names);
  EXPECT_EQ(Run({"eval", "--gt", Path("room/test"), "--predictions", Path("pred.csv")}), 0)
      << stderr_;
}

TEST_F(RegressorCommandsTest, FinetuneOnRealAndSyntheticKeepsTheBackbone) {
  Train("model.pt");
  ASSERT_EQ(Run({"finetune",
                 "--model",
                 Path("model.pt"),
                 "--data",
                 Path("room/train"),
                 "--synthetic",
                 Path("room/test"),
                 "--synthetic",
                 Path("room/test"),
                 "--epochs",
                 "2",
                 "--threads",
                 "1",
                 "--out",
                 Path("tuned.pt")}),
            0)
      << stderr_;
  const PoseRegressor base = PoseRegressor::Load(Path("model.pt"));
  const PoseRegressor tuned = PoseRegressor::Load(Path("tuned.pt"));
  const auto a = base.BackboneState();
  const auto b = tuned.BackboneState();
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_TRUE(a[i].bytes == b[i].bytes) << a[i].name;
  EXPECT_FALSE(base.HeadState()[0].bytes == tuned.HeadState()[0].bytes);
}

TEST_F(RegressorCommandsTest, FinetuneScopeAllTrainsTheBackboneToo) {
  Train("model.pt");
  ASSERT_EQ(Run({"finetune",
                 "--model",
                 Path("model.pt"),
                 "--data",
                 Path("room/train"),
                 "--scope",
                 "all",
                 "--epochs",
                 "1",
                 "--threads",
                 "1",
                 "--out",
                 Path("all.pt")}),
            0)
      << stderr_;
  const auto a = PoseRegressor::Load(Path("model.pt")).BackboneState();
  const auto b = PoseRegressor::Load(Path("all.pt")).BackboneState();
  ASSERT_EQ(a.size(), b.size());
  EXPECT_FALSE(a[0].bytes == b[0].bytes);
  ExpectError({"finetune",
               "--model",
               Path("model.pt"),
               "--data",
               Path("room/train"),
               "--scope",
               "backbone",
               "--out",
               Path("x.pt")},
              "--scope backbone");
}

TEST_F(RegressorCommandsTest, MapRelativeBadInputIsOneErrorLine) {
  Train("model.pt");
  const std::string train = Path("room/train");
  // No depth source for the coordinate targets.
  ExpectError({"train", "--data", train, "--regressor", "map-relative", "--out", Path("m.pt")},
              "pass --splat");
  ExpectError({"train", "--data", train, "--regressor", "scene", "--out", Path("m.pt")},
              "unknown regressor 'scene'");
  ExpectError({"train",
               "--data",
               train,
               "--regressor",
               "map-relative",
               "--coordinates",
               "forest",
               "--out",
               Path("m.pt")},
              "--coordinates");
  // A model of the other kind.
  ExpectError({"predict",
               "--model",
               Path("model.pt"),
               "--regressor",
               "map-relative",
               "--data",
               train,
               "--out",
               Path("p.csv")},
              "a model of kind 'image', not 'map-relative'");
  ExpectError(
      {"predict", "--model", Path("model.pt"), "--pnp", "--data", train, "--out", Path("p.csv")},
      "--pnp needs a map-relative model");
  // A pretrained head is not a pose regressor.
  MapPoseHeadModel::Create(SmallMapHead(4, 3, 8), 0).Save(Path("head.pt"));
  ExpectError({"predict", "--model", Path("head.pt"), "--data", train, "--out", Path("p.csv")},
              "kind 'map-head'");
  EXPECT_FALSE(fs::exists(dir_ / "m.pt"));
  EXPECT_FALSE(fs::exists(dir_ / "p.csv"));
}

// finetune --adapt: a small map-relative model (a 4x3-cell head reading the
// toy room's 32x24 frames, the frame refinement on) with targets from a wall
// splat in front of the cameras; frames reach the refinement's frames, and
// each bad input is one error line.
TEST_F(RegressorCommandsTest, FinetuneAdaptReachesTheMapsAndRefusesBadInput) {
  Train("model.pt");
  WriteWallSplat("wall.ply");
  {
    const DatasetImages data = LoadDatasetImages(Path("room/train"), DatasetOptions{}, 32, 24);
    const Intrinsics camera = ToyCamera(32, 24);
    TargetFrames frames{data.images, data.poses, {}, {}};
    AddSplatTargets(ReadScene(dir_ / "wall.ply"), Similarity{}, camera, 1, true, true, &frames);
    SceneCoordinateOptions options = SmallCoordinateNetwork(camera, 8);  // 32x24 input
    options.frame_refine.frames = 2;
    MapRegressor map = MapRegressor::Create(
        options, MapPoseHeadModel::Create(SmallMapHead(4, 3, 8), 0), data.poses, camera, 1);
    TrainOptions training;
    training.epochs = 1;
    training.threads = 1;
    CellRefineOptions refit;
    refit.epochs = 1;
    map.TrainCoordinates(
        data.images, frames.targets, training, refit, frames.fine_targets, data.poses);
    map.Save(Path("map.pt"));
  }
  const std::vector<std::string> adapt = {"finetune",
                                          "--model",
                                          Path("map.pt"),
                                          "--data",
                                          Path("room/train"),
                                          "--synthetic",
                                          Path("room/test"),
                                          "--epochs",
                                          "1",
                                          "--threads",
                                          "1"};
  const auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> args = adapt;
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  };
  ASSERT_EQ(Run(with({"--adapt", "frames", "--splat", Path("wall.ply"), "--out", Path("f.pt")})), 0)
      << stderr_;
  EXPECT_EQ(ReadModelKind(Path("f.pt")), "map-relative");
  EXPECT_NE(ReadTextFile(Path("f.pt")), ReadTextFile(Path("map.pt")));

  ExpectError(with({"--adapt", "map", "--out", Path("x.pt")}), "--adapt map: the synthetic");
  ExpectError(with({"--adapt", "all", "--out", Path("x.pt")}), "unknown adapt mode 'all'");
  ExpectError({"finetune",
               "--model",
               Path("model.pt"),
               "--data",
               Path("room/train"),
               "--synthetic",
               Path("room/test"),
               "--adapt",
               "map",
               "--splat",
               Path("wall.ply"),
               "--out",
               Path("x.pt")},
              "is an image-kind model");
  // A folder of images without poses; renders of another size.
  fs::create_directories(dir_ / "unposed");
  for (const auto& entry : fs::directory_iterator(dir_ / "room/test/images")) {
    fs::copy_file(entry.path(), dir_ / "unposed" / entry.path().filename());
  }
  std::vector<std::string> unposed = with({"--adapt", "frames", "--splat", Path("wall.ply")});
  unposed[6] = Path("unposed");
  unposed.insert(unposed.end(), {"--out", Path("x.pt")});
  ExpectError(unposed, "not a dataset with poses");
  ToySceneOptions large;
  large.frames = 8;
  large.width = 64;
  large.height = 48;
  WriteToyDataset(dir_ / "large", large);
  std::vector<std::string> resized = unposed;
  resized[6] = Path("large/test");
  ExpectError(resized, "images of 64x48, but the real dataset's");
  EXPECT_FALSE(fs::exists(dir_ / "x.pt"));
}

// Images of another aspect than the head's grid (2:1 against 4:3): the
// network's input follows the images (a 4x2 grid for the 4x3 head), and the
// head reads it.
TEST_F(RegressorCommandsTest, MapRelativeTrainsOnImagesOfAnotherAspect) {
  ToySceneOptions wide;
  wide.frames = 40;
  wide.width = 64;
  wide.height = 32;
  WriteToyDataset(dir_ / "wide", wide);
  WriteWallSplat("wall.ply");
  MapPoseHeadModel::Create(SmallMapHead(4, 3, 8), 0).Save(Path("head.pt"));
  ASSERT_EQ(Run({"train",
                 "--data",
                 Path("wide/train"),
                 "--regressor",
                 "map-relative",
                 "--head",
                 Path("head.pt"),
                 "--splat",
                 Path("wall.ply"),
                 "--coordinate-width",
                 "8",
                 "--epochs",
                 "1",
                 "--refine-epochs",
                 "1",
                 "--threads",
                 "1",
                 "--out",
                 Path("wide.pt")}),
            0)
      << stderr_;
  const MapRegressor model = MapRegressor::Load(Path("wide.pt"));
  EXPECT_EQ(model.info().coordinates.input_width, 32);
  EXPECT_EQ(model.info().coordinates.input_height, 16);
  ASSERT_EQ(Run({"predict",
                 "--model",
                 Path("wide.pt"),
                 "--data",
                 Path("wide/test"),
                 "--out",
                 Path("p.csv")}),
            0)
      << stderr_;
  const PoseTable predictions = ReadPoseTable(Path("p.csv"));
  ASSERT_EQ(predictions.names.size(), 10u);
  for (const Pose& pose : predictions.poses) EXPECT_TRUE(pose.translation.allFinite());
}

TEST_F(RegressorCommandsTest, OutOfFoldPredictsTheTrainingFrames) {
  ASSERT_EQ(Run({"predict",
                 "--out-of-fold",
                 "2",
                 "--fold-block",
                 "10",
                 "--data",
                 Path("room/train"),
                 "--input-size",
                 "32x24",
                 "--epochs",
                 "1",
                 "--threads",
                 "1",
                 "--out",
                 Path("oof.csv")}),
            0)
      << stderr_;
  const PoseTable predictions = ReadPoseTable(Path("oof.csv"));
  EXPECT_EQ(predictions.names, ReadPoseTable(Path("room/train/poses.csv")).names);
}

TEST_F(RegressorCommandsTest, BadInputIsOneErrorLine) {
  const std::string train = Path("room/train");
  // A model file of the wrong kind.
  ExpectError(
      {"predict", "--model", Path("room/train/poses.csv"), "--data", train, "--out", Path("p.csv")},
      "not a PoseCompass regressor model");
  ExpectError({"predict", "--data", train, "--out", Path("p.csv")}, "exactly one of --model");
  // Images of another shape than the network input.
  ExpectError(
      {"train", "--data", train, "--input-size", "32x32", "--epochs", "1", "--out", Path("m.pt")},
      "aspect");
  ExpectError({"train", "--data", train, "--input-size", "32by24", "--out", Path("m.pt")},
              "--input-size");
  // An image that does not decode.
  WriteFileAtomic(dir_ / "room/train/images/frame-000005.png", "garbage");
  ExpectError(
      {"train", "--data", train, "--input-size", "32x24", "--epochs", "1", "--out", Path("m.pt")},
      "frame-000005.png");
  // An empty dataset.
  CreateDirectories(dir_ / "empty");
  WriteFileAtomic(dir_ / "empty/poses.csv", "name,tx,ty,tz,qw,qx,qy,qz,image\n");
  ExpectError({"train", "--data", Path("empty"), "--input-size", "32x24", "--out", Path("m.pt")},
              "no frames");
  EXPECT_FALSE(fs::exists(dir_ / "m.pt"));
}

}  // namespace
}  // namespace posecompass
