// The map-relative regressor (DESIGN §7): coordinate targets from depth, the
// pose head's grid and file checks, a short pretraining that must learn, and
// the scene-coordinate network fitting a ray-cast room.
#include "posecompass/regressor/map_relative/map_regressor.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>
#include <utility>

#include "posecompass/regressor/common/toy_scene.h"
#include "posecompass/regressor/image/pose_regressor.h"
#include "posecompass/regressor/map_relative/map_test_util.h"
#include "posecompass/synth/ray_cast.h"
#include "posecompass/synth/rooms.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/statistics.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

constexpr int kThreads = 1;

// The small head of these tests: 8x6 cells, tokens 32 wide.
MapHeadOptions SmallHead() { return SmallMapHead(8, 6, 32); }

Intrinsics GridCamera(int cols, int rows) {
  Intrinsics camera;
  camera.width = cols * 8;
  camera.height = rows * 8;
  camera.fx = camera.fy = 0.8 * camera.width;
  camera.cx = camera.width / 2.0;
  camera.cy = camera.height / 2.0;
  return camera;
}

TEST(CoordinatesFromDepth, BackProjectsTheCellMedianThroughTheCellCentre) {
  const Intrinsics camera = GridCamera(4, 3);
  std::vector<float> depth(static_cast<size_t>(camera.width) * camera.height, 2.0f);
  std::vector<float> alpha(depth.size(), 1.0f);
  // Cell (1, 0): most pixels at 3 m, so the median is 3; cell (2, 0): no
  // valid depth; cell (3, 0): transparent.
  for (int y = 0; y < 8; ++y) {
    for (int x = 8; x < 16; ++x)
      depth[static_cast<size_t>(y) * camera.width + x] = (x == 8) ? 9.0f : 3.0f;
    for (int x = 16; x < 24; ++x) depth[static_cast<size_t>(y) * camera.width + x] = 0.0f;
    for (int x = 24; x < 32; ++x) alpha[static_cast<size_t>(y) * camera.width + x] = 0.2f;
  }
  Pose pose;
  pose.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()));
  pose.translation = Eigen::Vector3d(1, 2, 3);
  const CoordinateMap map = CoordinatesFromDepth(depth, &alpha, pose, camera);
  ASSERT_EQ(map.cols, 4);
  ASSERT_EQ(map.rows, 3);
  EXPECT_EQ(map.valid[map.Index(2, 0)], 0);
  EXPECT_EQ(map.valid[map.Index(3, 0)], 0);
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 4; ++col) {
      if (row == 0 && col >= 2) continue;
      ASSERT_EQ(map.valid[map.Index(col, row)], 1);
      const double d = (row == 0 && col == 1) ? 3.0 : 2.0;
      const Eigen::Vector3d in_camera =
          pose.Inverse() * map.points[map.Index(col, row)].cast<double>();
      EXPECT_NEAR(in_camera.z(), d, 1e-5);
      EXPECT_NEAR(camera.fx * in_camera.x() / in_camera.z() + camera.cx, 8 * col + 4, 1e-4);
      EXPECT_NEAR(camera.fy * in_camera.y() / in_camera.z() + camera.cy, 8 * row + 4, 1e-4);
    }
  }
  std::vector<float> short_depth(10, 1.0f);
  EXPECT_THROW(CoordinatesFromDepth(short_depth, nullptr, pose, camera), InputError);
}

TEST(MapPoseHead, ReadsAnyGridButOneGridPerCallAndRoundTripsThroughAFile) {
  const MapPoseHeadModel head = MapPoseHeadModel::Create(SmallHead(), 1);
  const PretrainingScene scene = MakePretrainingScene(5);
  const HeadSample sample = MakeHeadSample(scene, 6);  // a 20x15 or other grid, not 8x6
  MapFrame frame;
  frame.mean_t = scene.mean_t;
  frame.sigma_t = scene.sigma_t;
  const std::vector<Pose> other_grid = head.Predict({sample.map}, {scene.camera}, frame, kThreads);
  EXPECT_TRUE(other_grid[0].translation.allFinite());
  const CoordinateMap small_map =
      MakeHeadSample(MakePretrainingScene(5,
                                          [] {
                                            PretrainingSceneOptions o;
                                            o.image_sizes = {Eigen::Vector2i(64, 48)};
                                            return o;
                                          }()),
                     6)
          .map;
  try {
    head.Predict({sample.map, small_map}, {scene.camera, scene.camera}, frame, kThreads);
    FAIL() << "maps of two grids were accepted in one call";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("in one call"), std::string::npos) << e.what();
  }

  PretrainingSceneOptions options;
  options.image_sizes = {Eigen::Vector2i(64, 48)};
  const PretrainingScene small = MakePretrainingScene(7, options);
  const HeadSample query = MakeHeadSample(small, 8);
  frame.mean_t = small.mean_t;
  frame.sigma_t = small.sigma_t;
  const std::vector<Pose> before = head.Predict({query.map}, {small.camera}, frame, kThreads);
  const TempFolder folder("map_head");
  head.Save(folder / "head.pt");
  EXPECT_EQ(ReadModelKind(folder / "head.pt"), "map-head");
  const MapPoseHeadModel loaded = MapPoseHeadModel::Load(folder / "head.pt");
  const std::vector<Pose> after = loaded.Predict({query.map}, {small.camera}, frame, kThreads);
  EXPECT_EQ(before[0].translation, after[0].translation);
  EXPECT_EQ(before[0].rotation.coeffs(), after[0].rotation.coeffs());
  // A head file is not a map-relative model, nor an image model.
  EXPECT_THROW(MapRegressor::Load(folder / "head.pt"), InputError);
  EXPECT_THROW(PoseRegressor::Load(folder / "head.pt"), InputError);
}

// 300 steps of 32 samples, validated once on 24 held-out scenes x 4 queries.
HeadPretrainOptions ShortPretraining() {
  HeadPretrainOptions options;
  options.steps = 300;
  options.batch_size = 32;
  options.validation_scenes = 24;
  options.validation_samples_per_scene = 4;
  options.validate_every = 1000;
  options.threads = kThreads;
  return options;
}

TEST(MapPoseHead, ShortPretrainingLearnsOnHeldOutScenes) {
  MapPoseHeadModel head = MapPoseHeadModel::Create(SmallHead(), 2);
  HeadPretrainOptions options = ShortPretraining();
  const PretrainSummary summary = head.Pretrain(options);
  EXPECT_EQ(summary.samples, 300 * 32);
  // Measured on a 2-core x86-64 machine with the line rounds: 0.08 sigma_t
  // and 1.3 degrees on the held-out rooms (RANSAC-PnP alone on the same maps:
  // 0.05 sigma_t, 0.7 degrees); the bounds leave room for other CPUs' kernels.
  EXPECT_LT(summary.validation.median_translation_sigma, 0.15);
  EXPECT_LT(summary.validation.median_rotation_deg, 2.5);

  // The diagnosis reads the same held-out scenes: its head row is the
  // validation's, and the more supported of the head's and RANSAC-PnP's
  // poses is about as good as the better of the two.
  const std::vector<HeadDiagnosis> diagnosis = DiagnoseHead(head, options);
  ASSERT_EQ(diagnosis.size(), 1u);
  const HeadDiagnosis& room = diagnosis[0];
  EXPECT_EQ(room.kind, SceneKind::kRoom);
  EXPECT_EQ(room.head.samples, summary.validation.samples);
  // (in batches of 64 rather than one by one: float sums in another order)
  EXPECT_NEAR(room.head.median_translation_sigma,
              summary.validation.median_translation_sigma,
              1e-3 * summary.validation.median_translation_sigma);
  const double better =
      std::min(room.head.median_translation_sigma, room.pnp.median_translation_sigma);
  EXPECT_LE(room.supported.median_translation_sigma, 1.1 * better + 0.005);
  EXPECT_GT(room.pnp_found, 0.9);
}

// On a map made exactly from a pose, any head returns that pose: the rounds
// start at RANSAC-PnP's exact pose, where every residual is zero.
// On its own grid and on grids of other shapes (the head reads any grid).
TEST(MapPoseHead, AHeadGivenAnExactMapReturnsItsPose) {
  for (const Intrinsics& camera : {GridCamera(8, 6), GridCamera(9, 5), GridCamera(5, 9)}) {
    std::vector<float> depth(static_cast<size_t>(camera.width) * camera.height);
    for (int y = 0; y < camera.height; ++y) {
      for (int x = 0; x < camera.width; ++x) {
        depth[static_cast<size_t>(y) * camera.width + x] =
            static_cast<float>(1.5 + 0.02 * x + 0.3 * std::cos(0.2 * y));
      }
    }
    for (const HeadRounds rounds : {HeadRounds::kLine, HeadRounds::kAngle}) {
      MapHeadOptions options = SmallHead();
      options.rounds = rounds;
      const MapPoseHeadModel head = MapPoseHeadModel::Create(options, 3);
      for (int i = 0; i < 4; ++i) {
        Pose pose;
        pose.rotation = Eigen::Quaterniond(
            Eigen::AngleAxisd(0.7 * i + 0.2, Eigen::Vector3d(1, 0.5 * i, -0.3).normalized()));
        pose.translation = Eigen::Vector3d(0.4 * i, -0.2, 1.0 - 0.3 * i);
        const CoordinateMap map = CoordinatesFromDepth(depth, nullptr, pose, camera);
        MapFrame frame;
        frame.mean_t = Eigen::Vector3d(0.5, 0, 0.5);
        frame.sigma_t = 0.8;
        const Pose predicted = head.Predict({map}, {camera}, frame, kThreads)[0];
        const std::string where = fmt::format(
            "{} on {}x{} cells, pose {}", HeadRoundsName(rounds), map.cols, map.rows, i);
        EXPECT_LT((predicted.translation - pose.translation).norm(), 1e-3) << where;
        EXPECT_LT(predicted.rotation.angularDistance(pose.rotation), 1e-3) << where;
      }
    }
  }
}

// The network's input follows the camera's aspect: the pretrained grid when
// it matches, else about as many cells in the camera's shape.
TEST(MapInputFor, FollowsTheCamerasAspect) {
  const MapHeadOptions head;  // 20 x 15
  const auto input = [&](int width, int height) {
    Intrinsics camera;
    camera.width = width;
    camera.height = height;
    camera.fx = camera.fy = 500;
    camera.cx = width / 2.0;
    camera.cy = height / 2.0;
    return MapInputFor(head, camera);
  };
  EXPECT_EQ(input(640, 480), std::make_pair(160, 120));
  EXPECT_EQ(input(160, 120), std::make_pair(160, 120));
  EXPECT_EQ(input(1920, 1080), std::make_pair(184, 104));  // 23 x 13 cells
  EXPECT_EQ(input(720, 1280), std::make_pair(104, 184));   // portrait
  EXPECT_EQ(input(1000, 1000), std::make_pair(136, 136));  // 17 x 17
  // A small head: the grid keeps the aspect (4x2, not the 5x2 of sqrt rounding).
  Intrinsics wide = ToyCamera(64, 32);
  EXPECT_EQ(MapInputFor(SmallMapHead(4, 3, 8), wide), std::make_pair(32, 16));
}

// The head shipped before HeadRounds has no rounds field: it reads as line;
// a head set to angle saves and loads as angle, and predicts differently.
TEST(MapPoseHead, HeadsWrittenBeforeTheRoundsOptionSolveByLine) {
  const fs::path old_head = fs::path(POSECOMPASS_SOURCE_DIR) / "models" / "map_head_rooms.pt";
  MapPoseHeadModel head = MapPoseHeadModel::Load(old_head);
  EXPECT_EQ(head.options().rounds, HeadRounds::kLine);
  EXPECT_EQ(MapHeadOptions{}.rounds, HeadRounds::kAngle);
  PretrainingSceneOptions scene_options;
  scene_options.image_sizes = {Eigen::Vector2i(160, 120)};
  const PretrainingScene scene = MakePretrainingScene(11, scene_options);
  const HeadSample sample = MakeHeadSample(scene, 12);
  const MapFrame frame{scene.mean_t, scene.sigma_t};
  const Pose line = head.Predict({sample.map}, {scene.camera}, frame, kThreads)[0];
  head.SetRounds(HeadRounds::kAngle);
  const TempFolder folder("head_rounds");
  head.Save(folder / "head.pt");
  const MapPoseHeadModel loaded = MapPoseHeadModel::Load(folder / "head.pt");
  EXPECT_EQ(loaded.options().rounds, HeadRounds::kAngle);
  const Pose angle = loaded.Predict({sample.map}, {scene.camera}, frame, kThreads)[0];
  EXPECT_NE(line.translation, angle.translation);
  EXPECT_EQ(ParseHeadRounds("line", "test"), HeadRounds::kLine);
  EXPECT_THROW(ParseHeadRounds("ray", "--rounds"), InputError);
}

// A short pretraining on all three kinds reaches a stated error on every
// kind's held-out scenes, and on each the head is not far behind RANSAC-PnP
// on the same maps.
TEST(MapPoseHead, ShortPretrainingReachesItsErrorOnEveryKind) {
  MapPoseHeadModel head = MapPoseHeadModel::Create(SmallHead(), 2);
  HeadPretrainOptions options = ShortPretraining();
  options.kinds = {SceneKind::kRoom, SceneKind::kObject, SceneKind::kStreet};
  head.Pretrain(options);
  const std::vector<HeadDiagnosis> diagnosis = DiagnoseHead(head, options);
  ASSERT_EQ(diagnosis.size(), 3u);
  // Measured on a 2-core x86-64 machine (head / RANSAC-PnP, sigma_t): room
  // 0.072 / 0.076, object 0.025 / 0.026, street 0.011 / 0.011; the bounds
  // leave room for other CPUs' kernels.
  const double bounds[] = {0.15, 0.06, 0.03};
  for (size_t k = 0; k < diagnosis.size(); ++k) {
    const HeadDiagnosis& d = diagnosis[k];
    EXPECT_EQ(d.kind, options.kinds[k]);
    EXPECT_LT(d.head.median_translation_sigma, bounds[k]) << SceneKindName(d.kind);
    EXPECT_LT(d.head.median_rotation_deg, 2.5) << SceneKindName(d.kind);
    EXPECT_LE(d.head.median_translation_sigma, 1.1 * d.pnp.median_translation_sigma + 0.005)
        << SceneKindName(d.kind);
  }
}

// Pretraining takes the kinds in turn, and the diagnosis reports each kind
// in the order asked.
TEST(MapPoseHead, PretrainingAndDiagnosisTakeEveryKindInTurn) {
  MapPoseHeadModel head = MapPoseHeadModel::Create(SmallHead(), 4);
  HeadPretrainOptions options;
  options.steps = 3;
  options.batch_size = 8;
  options.samples_per_scene = 4;
  options.validation_scenes = 3;
  options.validation_samples_per_scene = 2;
  options.threads = kThreads;
  options.kinds = {SceneKind::kObject, SceneKind::kStreet};
  const PretrainSummary summary = head.Pretrain(options);
  EXPECT_EQ(summary.scenes, 6);
  options.kinds = {SceneKind::kStreet, SceneKind::kRoom, SceneKind::kObject};
  const std::vector<HeadDiagnosis> diagnosis = DiagnoseHead(head, options);
  ASSERT_EQ(diagnosis.size(), 3u);
  for (size_t k = 0; k < diagnosis.size(); ++k) {
    const HeadDiagnosis& d = diagnosis[k];
    EXPECT_EQ(d.kind, options.kinds[k]);
    EXPECT_EQ(d.head.samples, 6);
    for (const double fraction :
         {d.pnp_found, d.start_is_pnp, d.rounds_worse, d.supported_is_head}) {
      EXPECT_GE(fraction, 0.0);
      EXPECT_LE(fraction, 1.0);
    }
    EXPECT_GT(d.median_valid_cells, 0.0);
  }
  options.kinds.clear();
  EXPECT_THROW(options.Check(), InputError);
}

TEST(MapPoseHead, ErrorHoldsWhenTheWorldFrameTurns) {
  const MapPoseHeadModel head = MapPoseHeadModel::Create(SmallHead(), 9);
  PretrainingSceneOptions scene_options;
  scene_options.image_sizes = {Eigen::Vector2i(64, 48)};
  std::vector<Pose> truth, turned_truth, predicted, turned_predicted;
  std::vector<double> plain_errors, turned_errors;
  for (int s = 0; s < 12; ++s) {
    const PretrainingScene scene = MakePretrainingScene(100 + s, scene_options);
    HeadSample sample = MakeHeadSample(scene, 200 + s);
    MapFrame frame{scene.mean_t, scene.sigma_t};
    const Pose plain = head.Predict({sample.map}, {scene.camera}, frame, kThreads)[0];
    // The same scene in a world frame turned by 120 degrees about (1, 1, 1) and moved.
    Pose turn;
    turn.rotation =
        Eigen::Quaterniond(Eigen::AngleAxisd(2.0944, Eigen::Vector3d(1, 1, 1).normalized()));
    turn.translation = Eigen::Vector3d(5, -2, 1);
    for (size_t i = 0; i < sample.map.size(); ++i) {
      if (sample.map.valid[i] != 0)
        sample.map.points[i] = (turn * sample.map.points[i].cast<double>()).cast<float>();
    }
    frame.mean_t = turn * frame.mean_t;
    const Pose turned = head.Predict({sample.map}, {scene.camera}, frame, kThreads)[0];
    const Pose turned_true = turn * sample.world_from_cam;
    plain_errors.push_back((plain.translation - sample.world_from_cam.translation).norm() /
                           scene.sigma_t);
    turned_errors.push_back((turned.translation - turned_true.translation).norm() / scene.sigma_t);
  }
  EXPECT_LT(Median(plain_errors), 0.3);
  EXPECT_LT(Median(turned_errors), 0.3);
  EXPECT_LT(std::abs(Median(turned_errors) - Median(plain_errors)), 0.1);
}

// The colour-coded room ray cast along a 32-pose trajectory at the small
// head's grid: 8-bit images and exact coordinate targets.
struct RayCastRoom {
  MapHeadOptions grid = SmallHead();
  Intrinsics camera = ToyCamera(grid.cols * 8, grid.rows * 8);
  std::vector<Pose> poses = ToyTrajectory(32);
  ImageCache images;
  std::vector<CoordinateMap> targets;

  RayCastRoom() {
    const SyntheticScene room = ColourCodedRoom();
    images.width = camera.width;
    images.height = camera.height;
    for (const Pose& pose : poses) {
      images.names.push_back("toy/" + std::to_string(images.names.size()));
      const RayCastImage view = RayCastView(room, pose, camera);
      for (float value : view.rgb.data) {
        images.pixels.push_back(
            static_cast<uint8_t>(std::lround(255.0f * std::clamp(value, 0.0f, 1.0f))));
      }
      targets.push_back(CoordinatesFromDepth(view.depth.data, nullptr, pose, camera));
    }
  }
};

// Frame indices [0, n): every fourth (2, 6, 10, ...) held out, the rest training.
std::pair<std::vector<int>, std::vector<int>> EveryFourthHeldOut(int n) {
  std::vector<int> train, test;
  for (int i = 0; i < n; ++i) (i % 4 == 2 ? test : train).push_back(i);
  return {train, test};
}

// Whole-image epochs in batches of 8, no augmentation.
TrainOptions CoordinateTraining(int epochs) {
  TrainOptions training;
  training.epochs = epochs;
  training.batch_size = 8;
  training.augment = false;
  training.threads = kThreads;
  return training;
}

TEST(MapRegressor, CoordinateNetworkFitsARayCastRoomAndChecksItsFiles) {
  const RayCastRoom toy;
  const auto& [grid, camera, poses, images, targets] = toy;
  SceneCoordinateOptions options = SmallCoordinateNetwork(camera, 32);
  MapRegressor regressor =
      MapRegressor::Create(options, MapPoseHeadModel::Create(grid, 3), poses, camera, 4);
  const double untrained =
      MedianCoordinateError(regressor.PredictCoordinates(images, kThreads), targets);
  regressor.TrainCoordinates(images, targets, CoordinateTraining(150));
  const double trained =
      MedianCoordinateError(regressor.PredictCoordinates(images, kThreads), targets);
  // Measured: 0.10 m after 150 epochs (the room is 8 m across).
  EXPECT_LT(trained, 0.2 * untrained);

  const TempFolder folder("map_regressor");
  regressor.Save(folder / "model.pt");
  EXPECT_EQ(ReadModelKind(folder / "model.pt"), "map-relative");
  const MapRegressor loaded = MapRegressor::Load(folder / "model.pt");
  EXPECT_EQ(loaded.info().frame.sigma_t, regressor.info().frame.sigma_t);
  EXPECT_NEAR(
      MedianCoordinateError(loaded.PredictCoordinates(images, kThreads), targets), trained, 1e-9);
  try {
    PoseRegressor::Load(folder / "model.pt");
    FAIL() << "an image-kind load accepted a map-relative model";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("kind 'map-relative'"), std::string::npos) << e.what();
  }
  // A coordinate network whose grid is not the head's is taken (the head
  // reads any grid); one whose input is not made of whole cells is not.
  options.input_width = 80;
  EXPECT_NO_THROW(
      MapRegressor::Create(options, MapPoseHeadModel::Create(grid, 3), poses, camera, 4));
  options.input_width = 84;
  EXPECT_THROW(MapRegressor::Create(options, MapPoseHeadModel::Create(grid, 3), poses, camera, 4),
               InputError);
}

// The cell refit only moves the output layers, after the same image epochs:
// from one seed, the refit network fits its frames better than the one
// without, and bad refit options are refused.
TEST(MapRegressor, CellRefitLowersTheTrainingError) {
  const RayCastRoom toy;
  const auto& [grid, camera, poses, images, targets] = toy;
  const SceneCoordinateOptions options = SmallCoordinateNetwork(camera, 32);
  const TrainOptions training = CoordinateTraining(30);
  const auto train = [&](int refine_epochs) {
    MapRegressor regressor =
        MapRegressor::Create(options, MapPoseHeadModel::Create(grid, 3), poses, camera, 4);
    CellRefineOptions refine;
    refine.epochs = refine_epochs;
    regressor.TrainCoordinates(images, targets, training, refine);
    return MedianCoordinateError(regressor.PredictCoordinates(images, kThreads), targets);
  };
  const double plain = train(0);
  const double refit = train(60);
  EXPECT_LT(refit, 0.9 * plain) << "plain " << plain << " m, refit " << refit << " m";

  MapRegressor regressor =
      MapRegressor::Create(options, MapPoseHeadModel::Create(grid, 3), poses, camera, 4);
  CellRefineOptions bad;
  bad.epochs = -1;
  EXPECT_THROW(regressor.TrainCoordinates(images, targets, training, bad), InputError);
  bad.epochs = 1;
  bad.learning_rate = 0;
  EXPECT_THROW(regressor.TrainCoordinates(images, targets, training, bad), InputError);
}

// The patch index: held-out frames of the ray-cast room get their points from
// the training frames' patches; a training frame (by its name) never matches
// its own cells (the same pixels under another name are a new image, which
// does); the model file keeps the index.
TEST(MapRegressor, PatchIndexMapsHeldOutFramesAndNeverMatchesAFrameItself) {
  const RayCastRoom toy;
  const auto& [grid, camera, poses, images, targets] = toy;
  const auto [train_ids, test_ids] = EveryFourthHeldOut(static_cast<int>(poses.size()));
  const auto pick = [](const auto& all, const std::vector<int>& ids) {
    std::decay_t<decltype(all)> out;
    for (const int i : ids) out.push_back(all[static_cast<size_t>(i)]);
    return out;
  };
  const ImageCache train_images = images.Subset(train_ids);
  const ImageCache test_images = images.Subset(test_ids);
  const std::vector<CoordinateMap> train_targets = pick(targets, train_ids);
  const std::vector<CoordinateMap> test_targets = pick(targets, test_ids);

  SceneCoordinateOptions options = SmallCoordinateNetwork(camera, 32);
  options.source = CoordinateSource::kPatchIndex;
  MapRegressor regressor = MapRegressor::Create(
      options, MapPoseHeadModel::Create(grid, 3), pick(poses, train_ids), camera, 4);
  regressor.TrainCoordinates(train_images, train_targets, CoordinateTraining(1));
  const double held_out =
      MedianCoordinateError(regressor.PredictCoordinates(test_images, kThreads), test_targets);
  // Against the scene's mean point for every cell. Measured: 0.32 m against
  // 2.34 m (the room is 8 m across, a frame 8x6 cells).
  Eigen::Vector3d mean(0, 0, 0);
  int count = 0;
  for (const CoordinateMap& map : train_targets) {
    for (size_t c = 0; c < map.size(); ++c) {
      if (map.valid[c] == 0) continue;
      mean += map.points[c].cast<double>();
      ++count;
    }
  }
  std::vector<CoordinateMap> constant = test_targets;
  for (CoordinateMap& map : constant) {
    map.points.assign(map.size(), (mean / count).cast<float>());
    map.valid.assign(map.size(), 1);
  }
  const double baseline = MedianCoordinateError(constant, test_targets);
  EXPECT_LT(held_out, 0.25 * baseline) << held_out << " m against " << baseline << " m";

  // Training frame 0 queried as it is, with one byte changed (still frame 0
  // by its name), then under another name (a new view with its pixels).
  const CoordinateMap& own = train_targets[0];
  ImageCache frame = train_images.Subset({0});
  const CoordinateMap itself = regressor.PredictCoordinates(frame, kThreads)[0];
  frame.pixels[0] ^= 1;
  EXPECT_EQ(regressor.PredictCoordinates(frame, kThreads)[0].points, itself.points);
  frame.names = {"another/view"};
  const CoordinateMap changed = regressor.PredictCoordinates(frame, kThreads)[0];
  int valid = 0, own_in_itself = 0, own_in_changed = 0;
  for (size_t c = 0; c < own.size(); ++c) {
    if (own.valid[c] == 0) continue;
    ++valid;
    own_in_itself += itself.points[c] == own.points[c];
    own_in_changed += changed.points[c] == own.points[c];
  }
  EXPECT_EQ(own_in_itself, 0);
  EXPECT_GT(own_in_changed, valid * 9 / 10) << own_in_changed << " of " << valid;
  // Training frames (their maps kept from the build) mixed with held-out
  // frames (searched) come back in order, each as when queried alone.
  ImageCache mixed = train_images.Subset({0});
  mixed.Append(test_images.Subset({0}));
  mixed.Append(train_images.Subset({1}));
  const std::vector<CoordinateMap> parts = regressor.PredictCoordinates(mixed, kThreads);
  ASSERT_EQ(parts.size(), 3u);
  EXPECT_EQ(parts[0].points, itself.points);
  EXPECT_EQ(parts[1].points,
            regressor.PredictCoordinates(test_images.Subset({0}), kThreads)[0].points);
  EXPECT_EQ(parts[2].points,
            regressor.PredictCoordinates(train_images.Subset({1}), kThreads)[0].points);

  const TempFolder folder("patch_index");
  regressor.Save(folder / "model.pt");
  const MapRegressor loaded = MapRegressor::Load(folder / "model.pt");
  EXPECT_EQ(loaded.info().coordinates.source, CoordinateSource::kPatchIndex);
  const std::vector<CoordinateMap> before = regressor.PredictCoordinates(test_images, kThreads);
  const std::vector<CoordinateMap> after = loaded.PredictCoordinates(test_images, kThreads);
  for (size_t i = 0; i < before.size(); ++i) EXPECT_EQ(before[i].points, after[i].points);
  // Images of another size, and no valid target.
  EXPECT_THROW(regressor.PredictCoordinates(ImageCache{}, kThreads), InputError);
  std::vector<CoordinateMap> empty = train_targets;
  for (CoordinateMap& map : empty) map.valid.assign(map.valid.size(), 0);
  EXPECT_THROW(regressor.TrainCoordinates(train_images, empty, CoordinateTraining(1)), InputError);
  EXPECT_THROW(ParseCoordinateSource("forest", "--coordinates"), InputError);
}

// The median angle (degrees) at each frame's camera centre between a map's
// points and the target points, over cells valid in both.
double MedianAngleDeg(const std::vector<CoordinateMap>& maps,
                      const std::vector<CoordinateMap>& targets,
                      const std::vector<Pose>& poses) {
  std::vector<double> angles;
  for (size_t i = 0; i < maps.size(); ++i) {
    for (size_t c = 0; c < maps[i].size(); ++c) {
      if (maps[i].valid[c] == 0 || targets[i].valid[c] == 0) continue;
      const Eigen::Vector3d a = maps[i].points[c].cast<double>() - poses[i].translation;
      const Eigen::Vector3d b = targets[i].points[c].cast<double>() - poses[i].translation;
      angles.push_back(std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) *
                       180.0 / std::numbers::pi);
    }
  }
  return Median(angles);
}

// The ray-cast room split as EveryFourthHeldOut does, with fine targets (a
// point per 2x2 pixels) for the training frames.
struct HeldOutRoom {
  struct Maps {
    std::vector<Pose> train_poses, test_poses;
    std::vector<CoordinateMap> train_targets, test_targets, fine_targets;
  };
  MapHeadOptions grid;
  Intrinsics camera;
  Maps maps;
  ImageCache train_images, test_images;

  HeldOutRoom() {
    const RayCastRoom toy;
    grid = toy.grid;
    camera = toy.camera;
    const auto [train_ids, test_ids] = EveryFourthHeldOut(static_cast<int>(toy.poses.size()));
    const SyntheticScene room = ColourCodedRoom();
    for (const int i : train_ids) {
      const Pose& pose = toy.poses[static_cast<size_t>(i)];
      maps.train_poses.push_back(pose);
      maps.train_targets.push_back(toy.targets[static_cast<size_t>(i)]);
      maps.fine_targets.push_back(CoordinatesFromDepth(
          RayCastView(room, pose, toy.camera).depth.data, nullptr, pose, toy.camera, 2));
    }
    for (const int i : test_ids) {
      maps.test_poses.push_back(toy.poses[static_cast<size_t>(i)]);
      maps.test_targets.push_back(toy.targets[static_cast<size_t>(i)]);
    }
    train_images = toy.images.Subset(train_ids);
    test_images = toy.images.Subset(test_ids);
  }

  // The coordinate network trained `epochs` whole-image epochs on the
  // training frames (their targets, fine targets and poses), with the frame
  // refinement over `refine_frames` frames (0: off).
  MapRegressor TrainNetwork(int refine_frames, int epochs) const {
    SceneCoordinateOptions options = SmallCoordinateNetwork(camera, 32);
    options.frame_refine.frames = refine_frames;
    MapRegressor regressor = MapRegressor::Create(
        options, MapPoseHeadModel::Create(grid, 3), maps.train_poses, camera, 4);
    regressor.TrainCoordinates(train_images,
                               maps.train_targets,
                               CoordinateTraining(epochs),
                               {},
                               maps.fine_targets,
                               maps.train_poses);
    return regressor;
  }
};

TEST(MapRegressor, PatchIndexRefinementPlacesMatchesBelowACell) {
  const HeldOutRoom split;
  const auto& [grid, camera, maps, train_images, test_images] = split;
  const auto& [train_poses, test_poses, train_targets, test_targets, fine_targets] = maps;
  SceneCoordinateOptions options = SmallCoordinateNetwork(camera, 32);
  options.source = CoordinateSource::kPatchIndex;
  const auto build = [&](const std::vector<CoordinateMap>& fine) {
    MapRegressor regressor =
        MapRegressor::Create(options, MapPoseHeadModel::Create(grid, 3), train_poses, camera, 4);
    regressor.TrainCoordinates(train_images, train_targets, CoordinateTraining(1), {}, fine);
    return regressor;
  };
  const MapRegressor coarse = build({});
  const MapRegressor refined = build(fine_targets);
  const std::vector<CoordinateMap> refined_maps = refined.PredictCoordinates(test_images, kThreads);
  const double coarse_deg =
      MedianAngleDeg(coarse.PredictCoordinates(test_images, kThreads), test_targets, test_poses);
  const double refined_deg = MedianAngleDeg(refined_maps, test_targets, test_poses);
  // A cell subtends about 2 * atan(4 / 57.6) = 7.9 degrees here. Measured:
  // 1.34 degrees against 3.49.
  EXPECT_LT(refined_deg, 0.6 * coarse_deg) << refined_deg << " deg against " << coarse_deg;

  // The refinement travels with the model file.
  const TempFolder folder("patch_index_refined");
  refined.Save(folder / "model.pt");
  const std::vector<CoordinateMap> loaded =
      MapRegressor::Load(folder / "model.pt").PredictCoordinates(test_images, kThreads);
  for (size_t i = 0; i < loaded.size(); ++i) EXPECT_EQ(loaded[i].points, refined_maps[i].points);
  // Fine targets of another cell size, or too few of them.
  std::vector<CoordinateMap> wrong = fine_targets;
  wrong[1] = train_targets[1];
  MapRegressor fresh =
      MapRegressor::Create(options, MapPoseHeadModel::Create(grid, 3), train_poses, camera, 4);
  EXPECT_THROW(
      fresh.TrainCoordinates(train_images, train_targets, CoordinateTraining(1), {}, wrong),
      InputError);
  wrong = fine_targets;
  wrong.pop_back();
  EXPECT_THROW(
      fresh.TrainCoordinates(train_images, train_targets, CoordinateTraining(1), {}, wrong),
      InputError);
}

// The frame refinement: the network's maps, refined against the training
// frames nearest their RANSAC-PnP pose, point much closer along the true
// rays; a training frame gets its kept map (never matched against itself),
// alone or among other images; the frames travel with the model file.
TEST(MapRegressor, FrameRefinementMovesTheNetworksPointsOntoTheTrainingFrames) {
  const HeldOutRoom split;
  const auto& [grid, camera, maps, train_images, test_images] = split;
  const auto& [train_poses, test_poses, train_targets, test_targets, fine_targets] = maps;
  FrameRefineOptions refine;
  refine.frames = 3;
  const MapRegressor plain = split.TrainNetwork(0, 60);
  const MapRegressor refined = split.TrainNetwork(refine.frames, 60);
  const std::vector<CoordinateMap> refined_maps = refined.PredictCoordinates(test_images, kThreads);
  const double plain_deg =
      MedianAngleDeg(plain.PredictCoordinates(test_images, kThreads), test_targets, test_poses);
  const double refined_deg = MedianAngleDeg(refined_maps, test_targets, test_poses);
  // Measured: 1.13 degrees against 2.74 (a cell subtends about 7.9 here).
  EXPECT_LT(refined_deg, 0.6 * plain_deg) << refined_deg << " deg against " << plain_deg;

  // A training frame's kept map: not its own targets (it never matches
  // itself), the same alone and among other images.
  ImageCache frame = train_images.Subset({0});
  const CoordinateMap itself = refined.PredictCoordinates(frame, kThreads)[0];
  frame.names = {"another/view"};  // now another image, which may match frame 0
  const CoordinateMap changed = refined.PredictCoordinates(frame, kThreads)[0];
  const double itself_deg = MedianAngleDeg({itself}, {train_targets[0]}, {train_poses[0]});
  const double changed_deg = MedianAngleDeg({changed}, {train_targets[0]}, {train_poses[0]});
  // Measured: 0.98 degrees against 0.03 (the changed copy finds frame 0).
  EXPECT_GT(itself_deg, 2 * changed_deg) << itself_deg << " deg against " << changed_deg;
  ImageCache mixed = test_images.Subset({0});
  mixed.Append(train_images.Subset({0}));
  const std::vector<CoordinateMap> parts = refined.PredictCoordinates(mixed, kThreads);
  ASSERT_EQ(parts.size(), 2u);
  // (The network's batch of one and of two may differ in the last bits.)
  const auto farthest = [](const CoordinateMap& a, const CoordinateMap& b) {
    float most = 0.0f;
    for (size_t c = 0; c < a.size(); ++c) most = std::max(most, (a.points[c] - b.points[c]).norm());
    return most;
  };
  EXPECT_LT(farthest(parts[0], refined_maps[0]), 1e-4f);
  EXPECT_EQ(parts[1].points, itself.points);

  const TempFolder folder("frame_refine");
  refined.Save(folder / "model.pt");
  const MapRegressor loaded = MapRegressor::Load(folder / "model.pt");
  EXPECT_EQ(loaded.info().coordinates.frame_refine.frames, 3);
  const std::vector<CoordinateMap> after = loaded.PredictCoordinates(mixed, kThreads);
  for (size_t i = 0; i < after.size(); ++i) EXPECT_EQ(after[i].points, parts[i].points);
  // A model without the refinement loads without it.
  plain.Save(folder / "plain.pt");
  EXPECT_FALSE(MapRegressor::Load(folder / "plain.pt").info().coordinates.frame_refine.enabled());

  // No fine targets or poses; options out of range; the patch index.
  SceneCoordinateOptions options = SmallCoordinateNetwork(camera, 32);
  options.frame_refine = refine;
  MapRegressor fresh =
      MapRegressor::Create(options, MapPoseHeadModel::Create(grid, 3), train_poses, camera, 4);
  EXPECT_THROW(fresh.TrainCoordinates(train_images, train_targets, CoordinateTraining(1)),
               InputError);
  refine.reach = 0;
  EXPECT_THROW(refine.Check(), InputError);
  options.frame_refine = FrameRefineOptions{};
  options.source = CoordinateSource::kPatchIndex;
  EXPECT_THROW(options.Check(), InputError);
}

// Adaptation (DESIGN §7): synthetic views placed at four held-out poses
// (their ray-cast images with every byte's lowest bit flipped, so they are
// not the test images' pixels, and the exact depth at their poses as their
// targets). `head` leaves every map as it was; `frames` and `map` bring the
// maps of the test frames they see onto them.
TEST(MapRegressor, AdaptReachesTheMapsOnlyInFramesAndMapModes) {
  const HeldOutRoom split;
  const MapHeadOptions& grid = split.grid;
  const Intrinsics& camera = split.camera;
  const auto& [train_poses, test_poses, train_targets, test_targets, fine_targets] = split.maps;
  const TempFolder folder("adapt");
  split.TrainNetwork(3, 60).Save(folder / "baseline.pt");
  const SyntheticScene room = ColourCodedRoom();
  const std::vector<int> seen = {0, 1, 2, 3};  // test frames with a synthetic view at their pose
  TargetFrames real{split.train_images, train_poses, train_targets, {}};
  TargetFrames synthetic;
  synthetic.images = split.test_images.Subset(seen);
  for (uint8_t& byte : synthetic.images.pixels) byte ^= 1;
  // Renders of their own names (as the pipeline names them, by their folder).
  for (std::string& name : synthetic.images.names) name = "renders/" + name;
  for (const int i : seen) {
    const Pose& pose = test_poses[static_cast<size_t>(i)];
    const RayCastImage view = RayCastView(room, pose, camera);
    synthetic.poses.push_back(pose);
    synthetic.targets.push_back(CoordinatesFromDepth(view.depth.data, nullptr, pose, camera));
    synthetic.fine_targets.push_back(
        CoordinatesFromDepth(view.depth.data, nullptr, pose, camera, 2));
  }
  const ImageCache seen_images = split.test_images.Subset(seen);
  std::vector<CoordinateMap> seen_targets;
  std::vector<Pose> seen_poses;
  for (const int i : seen) {
    seen_targets.push_back(test_targets[static_cast<size_t>(i)]);
    seen_poses.push_back(test_poses[static_cast<size_t>(i)]);
  }
  TrainOptions head = FinetuneDefaults();
  head.epochs = 1;
  head.threads = kThreads;
  const auto adapt = [&](AdaptMode mode) {
    MapRegressor regressor = MapRegressor::Load(folder / "baseline.pt");
    MapAdaptOptions options;
    options.mode = mode;
    options.refine.epochs = 20;
    const AdaptSummary summary = regressor.Adapt(real, synthetic, options, head);
    EXPECT_EQ(summary.mode, mode);
    EXPECT_EQ(summary.head.epochs.size(), 1u);
    return regressor;
  };

  const MapRegressor baseline = MapRegressor::Load(folder / "baseline.pt");
  const std::vector<CoordinateMap> before =
      baseline.PredictCoordinates(split.test_images, kThreads);
  const std::vector<CoordinateMap> train_before =
      baseline.PredictCoordinates(split.train_images, kThreads);
  const double before_deg =
      MedianAngleDeg(baseline.PredictCoordinates(seen_images, kThreads), seen_targets, seen_poses);

  // head: every map byte-equal, the test frames' and the training frames'.
  const MapRegressor headed = adapt(AdaptMode::kHead);
  const std::vector<CoordinateMap> after = headed.PredictCoordinates(split.test_images, kThreads);
  ASSERT_EQ(after.size(), before.size());
  for (size_t i = 0; i < after.size(); ++i) EXPECT_EQ(after[i].points, before[i].points);
  const std::vector<CoordinateMap> train_after =
      headed.PredictCoordinates(split.train_images, kThreads);
  for (size_t i = 0; i < train_after.size(); ++i) {
    EXPECT_EQ(train_after[i].points, train_before[i].points);
  }

  for (const AdaptMode mode : {AdaptMode::kFrames, AdaptMode::kMap}) {
    const MapRegressor adapted = adapt(mode);
    const double after_deg =
        MedianAngleDeg(adapted.PredictCoordinates(seen_images, kThreads), seen_targets, seen_poses);
    EXPECT_LT(after_deg, 0.5 * before_deg)
        << AdaptModeName(mode) << ": " << after_deg << " deg against " << before_deg;
    // The synthetic frames travel with the model file.
    adapted.Save(folder / "adapted.pt");
    const MapRegressor loaded = MapRegressor::Load(folder / "adapted.pt");
    const std::vector<CoordinateMap> reloaded = loaded.PredictCoordinates(seen_images, kThreads);
    const std::vector<CoordinateMap> kept = adapted.PredictCoordinates(seen_images, kThreads);
    for (size_t i = 0; i < kept.size(); ++i) EXPECT_EQ(reloaded[i].points, kept[i].points);
  }

  // Bad input: no fine targets (frames), no coarse targets (map), renders of
  // another size, fewer poses than images, a patch-index model, a model
  // without the frame refinement in frames mode.
  MapRegressor regressor = MapRegressor::Load(folder / "baseline.pt");
  MapAdaptOptions options;
  options.mode = AdaptMode::kFrames;
  TargetFrames bad = synthetic;
  bad.fine_targets.clear();
  EXPECT_THROW(regressor.Adapt(real, bad, options, head), InputError);
  options.mode = AdaptMode::kMap;
  bad = synthetic;
  bad.targets.pop_back();
  EXPECT_THROW(regressor.Adapt(real, bad, options, head), InputError);
  bad = synthetic;
  bad.images.width = camera.width / 2;
  bad.images.height = camera.height * 2;
  EXPECT_THROW(regressor.Adapt(real, bad, options, head), InputError);
  bad = synthetic;
  bad.poses.pop_back();
  EXPECT_THROW(regressor.Adapt(real, bad, options, head), InputError);
  options.coordinates.epochs = -1;
  EXPECT_THROW(regressor.Adapt(real, synthetic, options, head), InputError);

  SceneCoordinateOptions plain = SmallCoordinateNetwork(camera, 32);
  MapRegressor unrefined =
      MapRegressor::Create(plain, MapPoseHeadModel::Create(grid, 3), train_poses, camera, 4);
  unrefined.TrainCoordinates(split.train_images, train_targets, CoordinateTraining(1));
  options = MapAdaptOptions{};
  options.mode = AdaptMode::kFrames;
  EXPECT_THROW(unrefined.Adapt(real, synthetic, options, head), InputError);
  plain.source = CoordinateSource::kPatchIndex;
  MapRegressor index =
      MapRegressor::Create(plain, MapPoseHeadModel::Create(grid, 3), train_poses, camera, 4);
  index.TrainCoordinates(split.train_images, train_targets, CoordinateTraining(1));
  options.mode = AdaptMode::kMap;
  try {
    index.Adapt(real, synthetic, options, head);
    FAIL() << "a patch-index model took --adapt map";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("patch-index"), std::string::npos) << e.what();
  }
  // head mode works with the patch index.
  options.mode = AdaptMode::kHead;
  EXPECT_NO_THROW(index.Adapt(real, synthetic, options, head));
}

// The entry points on maps computed before (a stored result's) give the
// bytes of those that compute the maps: the fine-tuned head (its model file)
// and both rows of predictions; the maps of images that follow others are
// those of the joined cache, beyond a whole batch of the network too.
TEST(MapRegressor, PrecomputedMapsGiveTheSameBytes) {
  const HeldOutRoom split;
  const auto& [train_poses, test_poses, train_targets, test_targets, fine_targets] = split.maps;
  const TempFolder folder("precomputed");
  split.TrainNetwork(3, 2).Save(folder / "baseline.pt");
  ImageCache synthetic = split.test_images.Subset({0, 1, 2});
  for (uint8_t& byte : synthetic.pixels) byte ^= 3;
  for (std::string& name : synthetic.names) name = "renders/" + name;
  ImageCache mixed = split.train_images;
  mixed.Append(synthetic);
  std::vector<Pose> poses = train_poses;
  poses.insert(poses.end(), test_poses.begin(), test_poses.begin() + 3);
  TrainOptions head = FinetuneDefaults();
  head.epochs = 1;
  head.threads = kThreads;

  MapRegressor computed = MapRegressor::Load(folder / "baseline.pt");
  computed.FinetuneHead(mixed, poses, head);
  MapRegressor given = MapRegressor::Load(folder / "baseline.pt");
  std::vector<CoordinateMap> maps = given.PredictCoordinates(split.train_images, kThreads);
  const std::vector<CoordinateMap> rendered =
      given.PredictCoordinatesAfter(split.train_images, synthetic, kThreads);
  maps.insert(maps.end(), rendered.begin(), rendered.end());
  given.FinetuneHeadOnMaps(maps, given.StartPoses(maps, kThreads), poses, head);
  computed.Save(folder / "computed.pt");
  given.Save(folder / "given.pt");
  EXPECT_EQ(ReadTextFile(folder / "computed.pt"), ReadTextFile(folder / "given.pt"));

  const MapPredictions both = computed.PredictBoth(split.test_images, kThreads);
  const std::vector<CoordinateMap> test_maps =
      given.PredictCoordinates(split.test_images, kThreads);
  const MapPredictions from_maps =
      given.PredictFromMaps(test_maps, given.StartPoses(test_maps, kThreads), kThreads);
  int failures = 0;
  const std::vector<Pose> pnp = computed.PredictPnp(split.test_images, kThreads, &failures);
  const std::vector<Pose> head_poses = computed.Predict(split.test_images, kThreads);
  ASSERT_EQ(from_maps.head.size(), both.head.size());
  EXPECT_EQ(from_maps.pnp_failures, failures);
  for (size_t i = 0; i < both.head.size(); ++i) {
    EXPECT_EQ(from_maps.head[i].translation, both.head[i].translation);
    EXPECT_EQ(from_maps.head[i].rotation.coeffs(), both.head[i].rotation.coeffs());
    EXPECT_EQ(head_poses[i].translation, both.head[i].translation);
    EXPECT_EQ(from_maps.pnp[i].translation, pnp[i].translation);
    EXPECT_EQ(from_maps.pnp[i].rotation.coeffs(), pnp[i].rotation.coeffs());
  }
  EXPECT_THROW(given.PredictFromMaps(test_maps, {}, kThreads), InputError);
  // The supported row takes each frame's pose from one of the two rows.
  ASSERT_EQ(both.supported.size(), both.head.size());
  int from_head = 0;
  for (size_t i = 0; i < both.head.size(); ++i) {
    const bool is_head = both.supported[i].translation == both.head[i].translation;
    EXPECT_TRUE(is_head || both.supported[i].translation == both.pnp[i].translation) << i;
    from_head += is_head ? 1 : 0;
  }
  EXPECT_EQ(both.head_supported, from_head);
  EXPECT_EQ(&both.Reported(PoseChoice::kHead), &both.head);
  EXPECT_EQ(&both.Reported(PoseChoice::kSupported), &both.supported);

  // 72 images before: the network's second batch (64 each) holds the last
  // 8 and the synthetic frames.
  ImageCache before = split.test_images;
  for (int copy = 0; copy < 8; ++copy) before.Append(split.test_images);
  before.names.clear();
  ImageCache joined = before;
  joined.Append(synthetic);
  const std::vector<CoordinateMap> all = given.PredictCoordinates(joined, kThreads);
  const std::vector<CoordinateMap> after =
      given.PredictCoordinatesAfter(before, synthetic, kThreads);
  ASSERT_EQ(after.size(), synthetic.size());
  for (size_t i = 0; i < after.size(); ++i) {
    EXPECT_EQ(after[i].points, all[before.size() + i].points) << i;
  }
}

// On a map made exactly from one pose, the supported choice between that
// pose and a moved one is the exact pose, whichever order they come in.
TEST(MoreSupportedPoses, NeverTakesTheWorseOfTwoWhereOneIsExact) {
  const Intrinsics camera = GridCamera(20, 15);
  std::vector<float> depth(static_cast<size_t>(camera.width) * camera.height);
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      depth[static_cast<size_t>(y) * camera.width + x] =
          static_cast<float>(2.0 + 0.01 * x + 0.5 * std::sin(0.1 * y));
    }
  }
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal;
  std::vector<CoordinateMap> maps;
  std::vector<Pose> exact, moved;
  for (int i = 0; i < 20; ++i) {
    Pose pose;
    pose.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(
        0.3 * i, Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized()));
    pose.translation = Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    maps.push_back(CoordinatesFromDepth(depth, nullptr, pose, camera));
    exact.push_back(pose);
    // From 1 cm and half a degree to 20 cm and 10 degrees off.
    const double size = 0.01 + 0.01 * i;
    Pose off = pose;
    off.translation += size * Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
    off.rotation = off.rotation * Eigen::Quaterniond(Eigen::AngleAxisd(
                                      0.9 * size, Eigen::Vector3d(normal(rng), 1, 0).normalized()));
    moved.push_back(off);
  }
  const std::vector<Intrinsics> cameras(maps.size(), camera);
  int exact_taken = -1;
  const std::vector<Pose> first = MoreSupportedPoses(maps, cameras, exact, moved, &exact_taken);
  EXPECT_EQ(exact_taken, 20);
  int moved_taken = -1;
  const std::vector<Pose> second = MoreSupportedPoses(maps, cameras, moved, exact, &moved_taken);
  EXPECT_EQ(moved_taken, 0);
  for (size_t i = 0; i < maps.size(); ++i) {
    EXPECT_EQ(first[i].translation, exact[i].translation) << i;
    EXPECT_EQ(second[i].translation, exact[i].translation) << i;
  }
  EXPECT_THROW(MoreSupportedPoses(maps, cameras, exact, {}), InputError);
}

TEST(PoseChoice, NamesRoundTrip) {
  for (const PoseChoice choice : {PoseChoice::kHead, PoseChoice::kSupported}) {
    EXPECT_EQ(ParsePoseChoice(PoseChoiceName(choice), "test"), choice);
  }
  EXPECT_THROW(ParsePoseChoice("pnp", "--pose"), InputError);
}

TEST(AdaptMode, NamesRoundTrip) {
  for (const AdaptMode mode : {AdaptMode::kHead, AdaptMode::kFrames, AdaptMode::kMap}) {
    EXPECT_EQ(ParseAdaptMode(AdaptModeName(mode), "test"), mode);
  }
  EXPECT_THROW(ParseAdaptMode("all", "--adapt"), InputError);
}

}  // namespace
}  // namespace posecompass
