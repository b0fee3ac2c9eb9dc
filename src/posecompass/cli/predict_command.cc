// posecompass predict: poses of a dataset's images from a model, or out-of-fold
// ("zero-shot") poses of the training frames from models trained on the other folds.
#include <spdlog/spdlog.h>

#include "posecompass/cli/cli_common.h"
#include "posecompass/cli/command_registry.h"
#include "posecompass/cli/regressor_flags.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/regressor/any_regressor.h"
#include "posecompass/regressor/common/dataset_images.h"
#include "posecompass/regressor/image/pose_regressor.h"
#include "posecompass/regressor/out_of_fold.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

struct PredictArguments {
  std::string model;
  std::string regressor;
  bool pnp = false;
  std::string pose;  // empty: head
  DatasetArgument data;
  bool split_given = false;
  OutOfFoldOptions folds{0, OutOfFoldOptions{}.block_size};
  ModelFlags new_model;
  TrainingFlags training;
  std::string out;
};

void RunPredict(PredictArguments args) {
  CheckOutputPath(args.out, "--out");
  const bool out_of_fold = args.folds.folds != 0;
  PC_CHECK_INPUT(out_of_fold != !args.model.empty(),
                 "predict needs exactly one of --model and --out-of-fold");
  // Out-of-fold predictions are for the training frames.
  if (out_of_fold && !args.split_given) args.data.split = "train";
  DatasetImages data;
  std::vector<Pose> predicted;
  if (out_of_fold) {
    PC_CHECK_INPUT(
        args.regressor.empty() || args.regressor == "image",
        "--out-of-fold trains image-kind models; the map-relative regressor's zero-shot "
        "difficulty is its pretrained head's predictions (predict --model on the train split)");
    args.folds.Check();
    const ModelOptions model = args.new_model.Options();
    args.training.options.Check();
    data = LoadDatasetImages(
        args.data.path, args.data.Options(), model.input_width, model.input_height);
    predicted = PredictOutOfFold(data.images, data.poses, model, args.training.options, args.folds);
  } else {
    AnyRegressor regressor = AnyRegressor::Load(
        args.model,
        args.regressor.empty() ? std::nullopt
                               : std::optional(ParseRegressorKind(args.regressor, "--regressor")));
    PC_CHECK_INPUT(!args.pnp || regressor.map() != nullptr,
                   "--pnp needs a map-relative model; {} is of kind image",
                   args.model);
    const PoseChoice pose =
        args.pose.empty() ? PoseChoice::kHead : ParsePoseChoice(args.pose, "--pose");
    PC_CHECK_INPUT(args.pose.empty() || regressor.map() != nullptr,
                   "--pose needs a map-relative model; {} is of kind image",
                   args.model);
    PC_CHECK_INPUT(!args.pnp || args.pose.empty(), "--pnp and --pose exclude each other");
    data = LoadDatasetImages(
        args.data.path, args.data.Options(), regressor.input_width(), regressor.input_height());
    if (args.pnp) {
      int failures = 0;
      predicted =
          regressor.map()->PredictPnp(data.images, args.training.options.threads, &failures);
      spdlog::info("RANSAC-PnP found no pose for {} of {} frames", failures, data.size());
    } else if (pose == PoseChoice::kSupported) {
      const MapPredictions both =
          regressor.map()->PredictBoth(data.images, args.training.options.threads);
      predicted = both.supported;
      spdlog::info(
          "the head's pose is the more supported for {} of {} frames (RANSAC-PnP's "
          "for the others)",
          both.head_supported,
          data.size());
    } else {
      predicted = regressor.Predict(data.images, args.training.options.threads);
    }
  }
  PoseTable table;
  for (size_t i = 0; i < data.size(); ++i) table.Add(data.names[i], predicted[i]);
  WritePoseTable(args.out, table);
  spdlog::info("wrote {} predictions to {}", table.size(), args.out);
}

void SetUpPredict(CLI::App& app) {
  auto args = std::make_shared<PredictArguments>();
  CLI::App* command = app.add_subcommand(
      "predict", "Predict poses with a model, or out-of-fold poses of the training frames");
  command->add_option("--model", args->model, "model file written by train or finetune");
  command->add_option(
      "--regressor",
      args->regressor,
      "image or map-relative: checked against the model's kind (default: the model's)");
  command->add_flag(
      "--pnp",
      args->pnp,
      "map-relative: RANSAC-PnP poses from the coordinate maps instead of the pose head");
  command
      ->add_option(
          "--pose",
          args->pose,
          "map-relative: head (the pose head's, the default) or supported (per frame the head's or "
          "RANSAC-PnP's, whichever the coordinate map supports more)")
      ->check(CLI::IsMember({"head", "supported"}));
  args->data.Add(command, "--data", "dataset to predict (folder or file)", "test");
  command->add_option("--out-of-fold",
                      args->folds.folds,
                      "instead of --model: train this many models, each on the other folds, and "
                      "predict the held-out frames (the split defaults to train)");
  command
      ->add_option("--fold-block",
                   args->folds.block_size,
                   "out-of-fold: frames per block of consecutive frames (block b goes to fold "
                   "b mod F)")
      ->capture_default_str();
  args->new_model.Add(command);
  args->training.Add(command, TrainOptions{});
  command->add_option("--out", args->out, "pose CSV to write")->required();
  command->callback([args, command] {
    PredictArguments copy = *args;
    copy.split_given = command->count("--split") > 0;
    RunPredict(std::move(copy));
  });
}

}  // namespace

PC_REGISTER_COMMAND("predict", SetUpPredict);

}  // namespace posecompass
