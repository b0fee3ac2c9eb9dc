// posecompass train: fits a pose regressor on a dataset's images: the image
// kind's whole network, or the map-relative kind's scene-coordinate network
// (on depth targets rendered from --splat) beside the pretrained pose head.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "posecompass/cli/cli_common.h"
#include "posecompass/cli/command_registry.h"
#include "posecompass/cli/regressor_flags.h"
#include "posecompass/io/dataset.h"
#include "posecompass/regressor/any_regressor.h"
#include "posecompass/regressor/common/dataset_images.h"
#include "posecompass/regressor/image/pose_regressor.h"

namespace posecompass {
namespace {

struct TrainArguments {
  DatasetArgument data;
  std::string regressor = "image";
  ModelFlags model;
  TrainingFlags training;
  SplatArgument splat;
  std::string camera;
  std::string head;
  std::string coordinates = "network";
  MapTrainingOptions map;  // the map-relative kind's options bound to flags
  std::string out;
};

void TrainImage(const TrainArguments& args) {
  const ModelOptions model = args.model.Options();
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

void TrainMap(const TrainArguments& args) {
  PC_CHECK_INPUT(
      args.splat.given(),
      "--regressor map-relative: the scene-coordinate targets need depth: pass --splat (the "
      "scene's 3DGS model, rendered at the training poses)");
  const Dataset dataset = args.data.Read();
  Intrinsics camera;
  if (!args.camera.empty()) {
    camera = ReadCamera(args.camera);
  } else {
    PC_CHECK_INPUT(dataset.intrinsics.has_value(),
                   "{}: the dataset carries no intrinsics; pass --camera (a camera.json)",
                   args.data.path);
    camera = *dataset.intrinsics;
  }
  const auto [width, height] = MapInputSize(args.head, camera);
  const DatasetImages data = LoadDatasetImages(args.data.path, args.data.Options(), width, height);
  MapTrainingOptions options = args.map;
  options.head = args.head;
  options.source = ParseCoordinateSource(args.coordinates, "--coordinates");
  options.training = args.training.Resolve(options.training);
  options.Check();
  MapTrainingReport report;
  const MapRegressor regressor = TrainMapRegressor(data.images,
                                                   data.poses,
                                                   camera,
                                                   args.splat.ReadScene(),
                                                   args.splat.ReadSplatFromWorld(),
                                                   options,
                                                   &report);
  regressor.Save(args.out);
  spdlog::info(
      "trained the scene-coordinate network on {} images for {} epochs in {:.1f} s; median 3D "
      "error on them {:.3f} m; wrote {}",
      data.size(),
      report.summary.epochs.size(),
      report.summary.seconds,
      report.train_error_m,
      args.out);
}

void RunTrain(const TrainArguments& args) {
  CheckOutputPath(args.out, "--out");
  args.training.options.Check();
  if (ParseRegressorKind(args.regressor, "--regressor") == RegressorKind::kMapRelative) {
    TrainMap(args);
  } else {
    TrainImage(args);
  }
}

void SetUpTrain(CLI::App& app) {
  auto args = std::make_shared<TrainArguments>();
  CLI::App* command = app.add_subcommand("train", "Train a pose regressor on a dataset");
  const TrainOptions coordinate = CoordinateTrainingDefaults();
  command->footer(fmt::format(
      "The defaults shown are the image kind's. With --regressor map-relative, --epochs, "
      "--batch-size, --lr, --weight-decay and --augment default to the scene-coordinate "
      "network's ({} epochs, batches of {}, lr {}, weight decay {}, augment {}), as in run.",
      coordinate.epochs,
      coordinate.batch_size,
      coordinate.learning_rate,
      coordinate.weight_decay,
      coordinate.augment));
  args->data.Add(command, "--data", "training dataset (folder or file)", "train");
  command
      ->add_option("--regressor",
                   args->regressor,
                   "image (a CNN from scratch) or map-relative (a scene-coordinate network "
                   "beside the pretrained pose head; needs --splat)")
      ->capture_default_str();
  args->model.Add(command);
  args->training.Add(command, TrainOptions{});
  args->splat.Add(command, /*required=*/false);
  command->add_option(
      "--camera", args->camera, "map-relative: camera.json (default: the dataset's)");
  command->add_option(
      "--head", args->head, "map-relative: pretrained pose head (default: the shipped one)");
  command
      ->add_option("--coordinates",
                   args->coordinates,
                   "map-relative: network (train the scene-coordinate network) or patch-index "
                   "(a nearest-neighbour index of the training patches; nothing trained)")
      ->check(CLI::IsMember({"network", "patch-index"}))
      ->capture_default_str();
  command
      ->add_option(
          "--coordinate-width", args->map.width, "map-relative: coordinate network channels")
      ->capture_default_str();
  command
      ->add_option("--refine-epochs",
                   args->map.refine.epochs,
                   "map-relative: epochs refitting the coordinate network's output layers on "
                   "shuffled cells of every frame after its image epochs (0: none)")
      ->capture_default_str();
  command
      ->add_option(
          "--refine-lr", args->map.refine.learning_rate, "map-relative: that refit's learning rate")
      ->capture_default_str();
  AddRefineFramesOption(command, &args->map.frame_refine.frames);
  command->add_option("--out", args->out, "model file to write (.pt)")->required();
  command->callback([args] { RunTrain(*args); });
}

}  // namespace

PC_REGISTER_COMMAND("train", SetUpTrain);

}  // namespace posecompass
