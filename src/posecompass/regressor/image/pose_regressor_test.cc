// Training, fine-tuning, saving and determinism of the pose regressor, on the
// toy room of toy_scene.h at 32x24 pixels (small enough for a slow machine).
#include "posecompass/regressor/image/pose_regressor.h"

#include <gtest/gtest.h>
#include <torch/script.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "posecompass/regressor/common/dataset_images.h"
#include "posecompass/regressor/common/toy_dataset_test_util.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/statistics.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

// One libtorch thread: the suite runs beside other tests, and OpenMP threads
// that spin on a busy machine are slower than one.
constexpr int kThreads = 1;

struct MedianErrors {
  double translation = 0.0;  // metres
  double rotation_deg = 0.0;
};

MedianErrors Errors(const std::vector<Pose>& predicted, const std::vector<Pose>& truth) {
  std::vector<double> translation, rotation;
  for (size_t i = 0; i < truth.size(); ++i) {
    translation.push_back((predicted[i].translation - truth[i].translation).norm());
    rotation.push_back(GeodesicAngle(predicted[i].rotation, truth[i].rotation) * 180.0 / M_PI);
  }
  return {Median(translation), Median(rotation)};
}

bool SameState(const std::vector<NamedTensorBytes>& a, const std::vector<NamedTensorBytes>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].name != b[i].name || a[i].bytes != b[i].bytes) return false;
  }
  return true;
}

// A TorchScript backbone: conv (stride 2) + batch norm + ReLU + 3x4 pooling,
// [B, 3, H, W] -> [B, 8 * 12]. `bad_shape` makes it return the 4-D map instead.
void WriteScriptBackbone(const fs::path& path, bool bad_shape) {
  torch::manual_seed(3);
  torch::jit::Module module("ToyBackbone");
  module.register_attribute("training", c10::BoolType::get(), true);
  module.register_parameter("weight", torch::randn({8, 3, 3, 3}) * 0.2, false);
  module.register_parameter("gamma", torch::ones({8}), false);
  module.register_parameter("beta", torch::zeros({8}), false);
  module.register_buffer("running_mean", torch::zeros({8}));
  module.register_buffer("running_var", torch::ones({8}));
  const std::string tail =
      bad_shape ? "return y" : "return torch.flatten(torch.adaptive_avg_pool2d(y, [3, 4]), 1)";
  module.define(R"(
def forward(self, x):
    y = torch.conv2d(x, self.weight, None, [2, 2], [1, 1])
    y = torch.batch_norm(y, self.gamma, self.beta, self.running_mean, self.running_var,
                         self.training, 0.1, 1e-5, False)
    y = torch.relu(y)
    )" + tail + "\n");
  module.save(path.string());
}

class RegressorTest : public ToyDatasetTest {
 protected:
  static void SetUpTestSuite() { WriteToyFrames("regressor_test"); }
};

TEST_F(RegressorTest, TrainingBeatsTheMeanPoseByFourTimes) {
  ASSERT_EQ(train_->size(), 180u);
  ASSERT_EQ(test_->size(), 60u);
  const Pose mean = MeanPose(train_->poses);
  const MedianErrors baseline = Errors(std::vector<Pose>(test_->size(), mean), test_->poses);
  PoseRegressor regressor = PoseRegressor::Create(SmallModel(), train_->poses, 7);
  const TrainSummary summary = regressor.Train(train_->images, train_->poses, Training(30));
  ASSERT_EQ(summary.epochs.size(), 30u);
  EXPECT_LT(summary.epochs.back().loss, summary.epochs.front().loss);
  const MedianErrors trained = Errors(regressor.Predict(test_->images, kThreads), test_->poses);
  std::fprintf(stderr,
               "median test error: mean pose %.3f m / %.2f deg, trained %.3f m / %.2f deg\n",
               baseline.translation,
               baseline.rotation_deg,
               trained.translation,
               trained.rotation_deg);
  // Measured: the mean pose is off by a median 1.21 m / 29.4 deg; the trained
  // model by 0.078 m / 1.08 deg (6.4% and 3.7% of it).
  EXPECT_LT(trained.translation, 0.25 * baseline.translation)
      << trained.translation << " m vs " << baseline.translation << " m";
  EXPECT_LT(trained.rotation_deg, 0.25 * baseline.rotation_deg)
      << trained.rotation_deg << " deg vs " << baseline.rotation_deg << " deg";
}

TEST_F(RegressorTest, SaveLoadPredictGivesTheSameOutput) {
  const auto [images, poses] = FirstTraining(60);
  PoseRegressor regressor = PoseRegressor::Create(SmallModel(), poses, 1);
  regressor.Train(images, poses, Training(2));
  const fs::path path = *folder_ / "save_load.pt";
  regressor.Save(path);
  const PoseRegressor loaded = PoseRegressor::Load(path);
  EXPECT_EQ(loaded.info().input_width, kWidth);
  EXPECT_EQ(loaded.info().backbone, BackboneKind::kBuiltin);
  EXPECT_EQ(loaded.info().sigma_t, regressor.info().sigma_t);
  EXPECT_EQ(loaded.info().translation_mean, regressor.info().translation_mean);
  const std::vector<Pose> a = regressor.Predict(test_->images, kThreads);
  const std::vector<Pose> b = loaded.Predict(test_->images, kThreads);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].translation, b[i].translation) << i;
    EXPECT_EQ(a[i].rotation.coeffs(), b[i].rotation.coeffs()) << i;
  }
}

TEST_F(RegressorTest, SameSeedAndThreadsGiveTheSameModelBytes) {
  const auto [images, poses] = FirstTraining(32);
  const auto train_and_save = [&](std::uint64_t seed, int threads, const std::string& name) {
    PoseRegressor regressor = PoseRegressor::Create(SmallModel(), poses, seed);
    TrainOptions options = Training(2, seed);
    options.threads = threads;
    regressor.Train(images, poses, options);
    regressor.Save(*folder_ / name);
    return ReadTextFile(*folder_ / name);
  };
  for (const int threads : {1, 2}) {
    const std::string first = train_and_save(5, threads, "seed5_a.pt");
    const std::string second = train_and_save(5, threads, "seed5_b.pt");
    EXPECT_TRUE(first == second) << "same seed, different bytes on " << threads << " threads";
  }
  EXPECT_FALSE(train_and_save(5, 1, "seed5.pt") == train_and_save(6, 1, "seed6.pt"))
      << "a different seed should change the model";
}

TEST_F(RegressorTest, FinetuneLeavesTheBackboneBitForBit) {
  const auto [images, poses] = FirstTraining(60);
  for (const bool augment : {false, true}) {
    PoseRegressor regressor = PoseRegressor::Create(SmallModel(), poses, 2);
    regressor.Train(images, poses, Training(1));
    const std::vector<NamedTensorBytes> backbone = regressor.BackboneState();
    const std::vector<NamedTensorBytes> head = regressor.HeadState();
    // Real plus "synthetic" (here the test frames) images.
    ImageCache both = images;
    both.Append(test_->images);
    std::vector<Pose> both_poses = poses;
    both_poses.insert(both_poses.end(), test_->poses.begin(), test_->poses.end());
    TrainOptions options = FinetuneDefaults();
    options.epochs = 2;
    options.threads = kThreads;
    options.augment = augment;
    const TrainSummary summary = regressor.FinetuneHead(both, both_poses, options);
    EXPECT_EQ(summary.images, 2 * 120);
    EXPECT_TRUE(SameState(regressor.BackboneState(), backbone)) << "augment " << augment;
    EXPECT_FALSE(SameState(regressor.HeadState(), head)) << "augment " << augment;
    // Batch-norm running statistics are among the compared buffers.
    const bool has_running_mean =
        std::any_of(backbone.begin(), backbone.end(), [](const auto& item) {
          return item.name.find("running_mean") != std::string::npos;
        });
    EXPECT_TRUE(has_running_mean);
  }
}

TEST_F(RegressorTest, TorchScriptBackboneTrainsFinetunesAndReloads) {
  const fs::path script = *folder_ / "backbone.pt";
  WriteScriptBackbone(script, false);
  const auto [images, poses] = FirstTraining(48);
  ModelOptions model = SmallModel();
  model.backbone_script = script;
  PoseRegressor regressor = PoseRegressor::Create(model, poses, 4);
  EXPECT_EQ(regressor.info().backbone, BackboneKind::kTorchScript);
  EXPECT_EQ(regressor.info().feature_dim, 8 * 12);
  const std::vector<NamedTensorBytes> initial = regressor.BackboneState();
  regressor.Train(images, poses, Training(2));
  const std::vector<NamedTensorBytes> trained = regressor.BackboneState();
  EXPECT_FALSE(SameState(trained, initial)) << "training should move the script backbone";
  TrainOptions finetune = FinetuneDefaults();
  finetune.epochs = 1;
  finetune.threads = kThreads;
  regressor.FinetuneHead(images, poses, finetune);
  EXPECT_TRUE(SameState(regressor.BackboneState(), trained));

  const fs::path path = *folder_ / "script_model.pt";
  regressor.Save(path);
  const PoseRegressor loaded = PoseRegressor::Load(path);
  EXPECT_EQ(loaded.info().backbone, BackboneKind::kTorchScript);
  EXPECT_TRUE(SameState(loaded.BackboneState(), regressor.BackboneState()));
  const std::vector<Pose> a = regressor.Predict(test_->images, kThreads);
  const std::vector<Pose> b = loaded.Predict(test_->images, kThreads);
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].translation, b[i].translation) << i;
}

TEST_F(RegressorTest, BadBackboneAndModelFilesAreInputErrors) {
  const auto [images, poses] = FirstTraining(20);
  ModelOptions model = SmallModel();
  model.backbone_script = *folder_ / "bad_shape.pt";
  WriteScriptBackbone(model.backbone_script, true);
  EXPECT_THROW(PoseRegressor::Create(model, poses, 0), InputError);
  model.backbone_script = *folder_ / "train" / "poses.csv";
  EXPECT_THROW(PoseRegressor::Create(model, poses, 0), InputError);

  // A text file, and a TorchScript module, are not regressor models.
  EXPECT_THROW(PoseRegressor::Load(*folder_ / "train" / "poses.csv"), InputError);
  const fs::path script = *folder_ / "only_backbone.pt";
  WriteScriptBackbone(script, false);
  try {
    PoseRegressor::Load(script);
    FAIL() << "a TorchScript file loaded as a model";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not a PoseCompass regressor model"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(PoseRegressor::Load(*folder_ / "missing.pt"), InputError);
}

TEST_F(RegressorTest, EmptyOrMismatchedInputsAreInputErrors) {
  EXPECT_THROW(PoseRegressor::Create(SmallModel(), {}, 0), InputError);
  // Two poses at one centre: sigma_t = 0.
  EXPECT_THROW(PoseRegressor::Create(SmallModel(), {Pose{}, Pose{}}, 0), InputError);
  const auto [images, poses] = FirstTraining(20);
  PoseRegressor regressor = PoseRegressor::Create(SmallModel(), poses, 0);
  EXPECT_THROW(regressor.Train(ImageCache{kWidth, kHeight, {}}, {}, Training(1)), InputError);
  EXPECT_THROW(
      regressor.Train(images, std::vector<Pose>(poses.begin(), poses.begin() + 5), Training(1)),
      InputError);
  ImageCache wrong_size;
  wrong_size.width = 16;
  wrong_size.height = 12;
  wrong_size.pixels.assign(16 * 12 * 3, 0);
  EXPECT_THROW(regressor.Predict(wrong_size), InputError);

  const fs::path empty = *folder_ / "empty";
  CreateDirectories(empty);
  WriteFileAtomic(empty / "poses.csv", "name,tx,ty,tz,qw,qx,qy,qz,image\n");
  EXPECT_THROW(LoadDatasetImages(empty, {}, kWidth, kHeight), InputError);
}

}  // namespace
}  // namespace posecompass
