// The learned residual CNN on a colour cast plus blur, and TorchScript modules
// as alignment models.
#include "posecompass/align/neural_alignment.h"

#include <gtest/gtest.h>
#include <torch/script.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>

#include "posecompass/align/align_renders.h"
#include "posecompass/align/align_test_util.h"
#include "posecompass/image/image_io.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/regressor/common/toy_scene.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

TEST(LearnedAlignmentTest, LowersTheHeldOutL1OnACastAndBlur) {
  const Intrinsics camera = ToyCamera(48, 36);
  std::vector<Image> renders, reals;
  for (const Pose& pose : ToyTrajectory(50)) {
    renders.push_back(RenderToyView(pose, camera));
    reals.push_back(align_test::CastAndBlur(renders.back()));
  }
  LearnedAlignmentOptions options;
  options.steps = 150;
  options.crop = 32;
  options.threads = 1;
  options.seed = 1;
  LearnedAlignmentSummary summary;
  const LearnedAlignment alignment = LearnedAlignment::Train(renders, reals, options, &summary);
  EXPECT_EQ(summary.train_pairs + summary.heldout_pairs, 50);
  EXPECT_EQ(summary.heldout_pairs, 10);
  std::fprintf(stderr,
               "held-out L1 %.4f -> %.4f, PSNR %.2f -> %.2f dB\n",
               summary.heldout_before.l1,
               summary.heldout_after.l1,
               summary.heldout_before.psnr_db,
               summary.heldout_after.psnr_db);
  // Measured: L1 0.093 -> 0.0066, PSNR 19.1 -> 39.4 dB.
  EXPECT_LT(summary.heldout_after.l1, 0.5 * summary.heldout_before.l1)
      << summary.heldout_before.l1 << " -> " << summary.heldout_after.l1;
  EXPECT_GT(summary.heldout_after.psnr_db, summary.heldout_before.psnr_db + 3.0);
  const Image a = alignment.Apply(renders[4]);
  const Image b = alignment.Apply(renders[4]);
  EXPECT_EQ(a.data, b.data);
}

TEST(LearnedAlignmentTest, RejectsTooFewOrMismatchedPairs) {
  const Image small(16, 12, 3, 0.5f);
  const Image large(32, 24, 3, 0.5f);
  LearnedAlignmentOptions options;
  EXPECT_THROW(LearnedAlignment::Train({small}, {small}, options, nullptr), InputError);
  EXPECT_THROW(LearnedAlignment::Train({small, small}, {small, large}, options, nullptr),
               InputError);
}

class ScriptAlignmentTest : public ::testing::Test {
 protected:
  fs::path WriteModule(const std::string& name, const std::string& body) {
    torch::jit::Module module("Align");
    module.define("def forward(self, render, real):\n    return " + body + "\n");
    module.save((folder_ / name).string());
    return folder_ / name;
  }

  TempFolder temp_{"script_alignment"};
  fs::path folder_ = temp_.path();
};

TEST_F(ScriptAlignmentTest, RunsTheModuleOnRenderAndReal) {
  const ScriptAlignment model =
      ScriptAlignment::Load(WriteModule("mean.pt", "0.5 * (render + real)"));
  Image render(8, 6, 3), real(8, 6, 3);
  for (size_t k = 0; k < render.data.size(); ++k) {
    render.data[k] = static_cast<float>(k % 7) / 7.0f;
    real.data[k] = static_cast<float>(k % 5) / 5.0f;
  }
  const Image aligned = model.Apply(render, real);
  ASSERT_EQ(aligned.width, 8);
  ASSERT_EQ(aligned.height, 6);
  for (size_t k = 0; k < render.data.size(); ++k) {
    EXPECT_FLOAT_EQ(aligned.data[k], 0.5f * (render.data[k] + real.data[k])) << k;
  }
}

TEST_F(ScriptAlignmentTest, BadModulesAreInputErrors) {
  const Image image(8, 6, 3, 0.5f);
  const ScriptAlignment cropping =
      ScriptAlignment::Load(WriteModule("crop.pt", "render[:, :, :2, :]"));
  EXPECT_THROW(cropping.Apply(image, image), InputError);
  EXPECT_THROW(cropping.Apply(image, Image(4, 3, 3, 0.5f)), InputError);
  WriteFileAtomic(folder_ / "text.pt", "not torchscript");
  EXPECT_THROW(ScriptAlignment::Load(folder_ / "text.pt"), InputError);
  EXPECT_THROW(ScriptAlignment::Load(folder_ / "missing.pt"), InputError);
}

TEST_F(ScriptAlignmentTest, AlignsAFolderWithTheNearestRealImage) {
  // A module that returns the real image: the output must be the nearest real frame.
  ToySceneOptions toy;
  toy.frames = 40;
  WriteToyDataset(folder_ / "room", toy);
  AlignOptions options;
  options.method = AlignMethod::kModel;
  options.model = WriteModule("real.pt", "real");
  const Dataset real = ReadDataset(folder_ / "room" / "train");
  const AlignSummary summary =
      AlignRenderFolder(folder_ / "room" / "test", real, folder_ / "out", options);
  EXPECT_EQ(summary.images, 10);
  const PoseTable table = ReadPoseTable(folder_ / "out" / "poses.csv");
  ASSERT_EQ(table.size(), 10u);
  for (size_t i = 0; i < table.size(); ++i) {
    const Image aligned = ReadPng(folder_ / "out" / table.extras[i][0]);
    const Image reference =
        ReadPng(folder_ / "room" / "train" / "images" / (table.extras[i][1] + ".png"));
    EXPECT_EQ(aligned.data, reference.data) << table.names[i];
  }
}

}  // namespace
}  // namespace posecompass
