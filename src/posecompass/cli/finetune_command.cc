// posecompass finetune: trains a model's head on real plus synthetic images with
// the backbone frozen (parameters and batch-norm statistics).
#include <spdlog/spdlog.h>

#include "posecompass/cli/cli_common.h"
#include "posecompass/cli/command_registry.h"
#include "posecompass/cli/regressor_flags.h"
#include "posecompass/regressor/any_regressor.h"
#include "posecompass/regressor/common/dataset_images.h"
#include "posecompass/regressor/image/pose_regressor.h"

namespace posecompass {
namespace {

struct FinetuneArguments {
  std::string model;
  std::string regressor;
  std::string scope = "head";
  DatasetArgument data;
  std::vector<std::string> synthetic;
  TrainingFlags training;
  std::string out;
};

void RunFinetune(const FinetuneArguments& args) {
  CheckOutputPath(args.out, "--out");
  args.training.options.Check();
  AnyRegressor regressor = AnyRegressor::Load(
      args.model,
      args.regressor.empty() ? std::nullopt
                             : std::optional(ParseRegressorKind(args.regressor, "--regressor")));
  const int width = regressor.input_width();
  const int height = regressor.input_height();
  DatasetImages data = LoadDatasetImages(args.data.path, args.data.Options(), width, height);
  const size_t real = data.size();
  for (const std::string& folder : args.synthetic) {
    data.Append(LoadDatasetImages(folder, DatasetOptions{}, width, height));
  }
  spdlog::info("fine-tuning the {} on {} real + {} synthetic images",
               args.scope == "all" ? "whole network" : "head",
               real,
               data.size() - real);
  PC_CHECK_INPUT(
      args.scope == "head" || args.scope == "all", "--scope {}: expected head or all", args.scope);
  PC_CHECK_INPUT(args.scope == "head" || regressor.image() != nullptr,
                 "--scope all trains every layer of an image-kind model; {} is map-relative (its "
                 "coordinate network stays frozen)",
                 args.model);
  const TrainSummary summary =
      args.scope == "all" ? regressor.image()->Train(data.images, data.poses, args.training.options)
                          : regressor.FinetuneHead(data.images, data.poses, args.training.options);
  regressor.Save(args.out);
  spdlog::info("fine-tuned for {} epochs in {:.1f} s, final loss {:.4f}; wrote {}",
               summary.epochs.size(),
               summary.seconds,
               summary.epochs.back().loss,
               args.out);
}

void SetUpFinetune(CLI::App& app) {
  auto args = std::make_shared<FinetuneArguments>();
  CLI::App* command = app.add_subcommand(
      "finetune", "Fine-tune a model's head (backbone frozen) on real + synthetic images");
  command->add_option("--model", args->model, "model file written by train")->required();
  command->add_option(
      "--regressor",
      args->regressor,
      "image or map-relative: checked against the model's kind (default: the model's)");
  args->data.Add(command, "--data", "real training dataset (folder or file)", "train");
  command->add_option("--synthetic",
                      args->synthetic,
                      "synthetic dataset, e.g. a render folder with poses.csv (repeatable)");
  command
      ->add_option("--scope",
                   args->scope,
                   "head (the backbone or coordinate network frozen) or all (image kind: every "
                   "layer trained)")
      ->capture_default_str();
  args->training.Add(command, FinetuneDefaults());
  command->add_option("--out", args->out, "fine-tuned model file to write (.pt)")->required();
  command->callback([args] { RunFinetune(*args); });
}

}  // namespace

PC_REGISTER_COMMAND("finetune", SetUpFinetune);

}  // namespace posecompass
