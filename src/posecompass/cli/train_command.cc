// posecompass train: fits the whole pose regressor on a dataset's images.
#include <spdlog/spdlog.h>

#include "posecompass/cli/cli_common.h"
#include "posecompass/cli/command_registry.h"
#include "posecompass/cli/regressor_flags.h"
#include "posecompass/regressor/dataset_images.h"
#include "posecompass/regressor/pose_regressor.h"

namespace posecompass {
namespace {

struct TrainArguments {
  DatasetArgument data;
  ModelFlags model;
  TrainingFlags training;
  std::string out;
};

void RunTrain(const TrainArguments& args) {
  CheckOutputPath(args.out, "--out");
  const ModelOptions model = args.model.Options();
  args.training.options.Check();
  const DatasetImages data =
      LoadDatasetImages(args.data.path, args.data.Options(), model.input_width, model.input_height);
  PoseRegressor regressor = PoseRegressor::Create(model, data.poses, args.training.options.seed);
  const TrainSummary summary = regressor.Train(data.images, data.poses, args.training.options);
  regressor.Save(args.out);
  spdlog::info(
      "trained on {} images for {} epochs in {:.1f} s ({:.0f} images/s), final loss {:.4f}; wrote "
      "{}",
      data.size(),
      summary.epochs.size(),
      summary.seconds,
      summary.ImagesPerSecond(),
      summary.epochs.back().loss,
      args.out);
}

void SetUpTrain(CLI::App& app) {
  auto args = std::make_shared<TrainArguments>();
  CLI::App* command =
      app.add_subcommand("train", "Train the pose regressor (whole network) on a dataset");
  args->data.Add(command, "--data", "training dataset (folder or file)", "train");
  args->model.Add(command);
  args->training.Add(command, TrainOptions{});
  command->add_option("--out", args->out, "model file to write (.pt)")->required();
  command->callback([args] { RunTrain(*args); });
}

}  // namespace

PC_REGISTER_COMMAND("train", SetUpTrain);

}  // namespace posecompass
