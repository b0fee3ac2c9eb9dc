// posecompass finetune: trains a model's head on real plus synthetic images with
// the backbone frozen (parameters and batch-norm statistics); a map-relative
// model's adaptation can also reach its maps (--adapt frames|map, DESIGN §7).
#include <spdlog/spdlog.h>

#include "posecompass/cli/cli_common.h"
#include "posecompass/cli/command_registry.h"
#include "posecompass/cli/regressor_flags.h"
#include "posecompass/io/frame_image.h"
#include "posecompass/regressor/any_regressor.h"
#include "posecompass/regressor/common/dataset_images.h"
#include "posecompass/regressor/image/pose_regressor.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

struct FinetuneArguments {
  std::string model;
  std::string regressor;
  std::string scope = "head";
  DatasetArgument data;
  std::vector<std::string> synthetic;
  TrainingFlags training;
  std::string adapt = "head";
  SplatArgument splat;
  std::string camera;
  std::string out;
};

// The size of the first image of a dataset (its images share the camera).
std::pair<int, int> FirstImageSize(const Dataset& dataset) {
  PC_CHECK_INPUT(!dataset.frames.empty(), "{}: no frames", dataset.root.string());
  const Image image = ReadFrameImage(dataset, dataset.frames.front());
  return {image.width, image.height};
}

// Throws InputError unless every --synthetic folder is a dataset with poses
// whose images are the size of the real dataset's.
void CheckSyntheticFolders(const FinetuneArguments& args, const Dataset& real) {
  if (args.synthetic.empty()) return;
  const auto [width, height] = FirstImageSize(real);
  for (const std::string& folder : args.synthetic) {
    Dataset synthetic;
    try {
      synthetic = ReadDataset(folder, DatasetOptions{});
    } catch (const InputError& e) {
      ThrowInputError(
          "--synthetic {}: not a dataset with poses (a render folder holds "
          "poses.csv beside its images): {}",
          folder,
          e.what());
    }
    PC_CHECK_INPUT(!synthetic.frames.empty(), "--synthetic {}: no posed frames", folder);
    const auto [w, h] = FirstImageSize(synthetic);
    PC_CHECK_INPUT(w == width && h == height,
                   "--synthetic {}: images of {}x{}, but the real dataset's ({}) are {}x{}: "
                   "render them with the dataset's camera",
                   folder,
                   w,
                   h,
                   args.data.path,
                   width,
                   height);
  }
}

// The camera the adaptation's targets are rendered through: the model's
// (at its input size); a --camera must agree with it.
Intrinsics AdaptCamera(const FinetuneArguments& args, const MapRegressor& map) {
  const Intrinsics& own = map.info().camera;
  if (args.camera.empty()) return own;
  const Intrinsics given = ReadCamera(args.camera).Resized(own.width, own.height);
  const auto close = [](double a, double b) { return std::abs(a - b) <= 1e-3 * std::abs(b); };
  PC_CHECK_INPUT(close(given.fx, own.fx) && close(given.fy, own.fy) && close(given.cx, own.cx) &&
                     close(given.cy, own.cy),
                 "--camera {}: not the camera the model {} was trained with (fx {:.2f} against "
                 "{:.2f} at {}x{})",
                 args.camera,
                 args.model,
                 given.fx,
                 own.fx,
                 own.width,
                 own.height);
  return own;
}

void RunFinetune(const FinetuneArguments& args) {
  CheckOutputPath(args.out, "--out");
  args.training.options.Check();
  const AdaptMode mode = ParseAdaptMode(args.adapt, "--adapt");
  PC_CHECK_INPUT(
      args.scope == "head" || args.scope == "all", "--scope {}: expected head or all", args.scope);
  AnyRegressor regressor = AnyRegressor::Load(
      args.model,
      args.regressor.empty() ? std::nullopt
                             : std::optional(ParseRegressorKind(args.regressor, "--regressor")));
  PC_CHECK_INPUT(mode == AdaptMode::kHead || regressor.map() != nullptr,
                 "--adapt {}: {} is an image-kind model, which has no coordinate maps to adapt "
                 "(use --adapt head)",
                 args.adapt,
                 args.model);
  PC_CHECK_INPUT(mode == AdaptMode::kHead || args.splat.given(),
                 "--adapt {}: the synthetic frames' targets are the splat's depth at their "
                 "poses: pass --splat (and --splat-from-world when the dataset's frame is not the "
                 "splat's)",
                 args.adapt);
  PC_CHECK_INPUT(mode == AdaptMode::kHead || !args.synthetic.empty(),
                 "--adapt {}: no --synthetic frames to adapt to",
                 args.adapt);
  PC_CHECK_INPUT(args.scope == "head" || regressor.image() != nullptr,
                 "--scope all trains every layer of an image-kind model; {} is map-relative (its "
                 "coordinate network stays frozen; see --adapt)",
                 args.model);
  PC_CHECK_INPUT(args.scope == "head" || mode == AdaptMode::kHead,
                 "--scope all and --adapt {} do not go together",
                 args.adapt);
  const Dataset real_dataset = args.data.Read();
  CheckSyntheticFolders(args, real_dataset);
  const int width = regressor.input_width();
  const int height = regressor.input_height();
  DatasetImages real = LoadDatasetImages(args.data.path, args.data.Options(), width, height);
  DatasetImages synthetic;
  for (const std::string& folder : args.synthetic) {
    DatasetImages renders = LoadDatasetImages(folder, DatasetOptions{}, width, height);
    // Named by their folder: a render never takes a real frame's name.
    renders.QualifyNames(folder);
    synthetic.Append(renders);
  }
  spdlog::info("fine-tuning the {} on {} real + {} synthetic images{}",
               args.scope == "all" ? "whole network" : "head",
               real.size(),
               synthetic.size(),
               regressor.map() != nullptr ? fmt::format(" (adapt {})", args.adapt) : "");
  TrainSummary summary;
  if (args.scope == "all") {
    real.Append(synthetic);
    summary = regressor.image()->Train(real.images, real.poses, args.training.options);
  } else {
    TargetFrames real_frames{std::move(real.images), std::move(real.poses), {}, {}};
    TargetFrames synthetic_frames{std::move(synthetic.images), std::move(synthetic.poses), {}, {}};
    if (MapRegressor* map = regressor.map(); map != nullptr) {
      const AdaptTargetsNeeded needed = AdaptTargets(mode, map->info());
      if (needed.any()) {
        const Intrinsics camera = AdaptCamera(args, *map);
        const GaussianScene splat = args.splat.ReadScene();
        const Similarity splat_from_world = args.splat.ReadSplatFromWorld();
        const int threads = args.training.options.threads;
        AddSplatTargets(splat,
                        splat_from_world,
                        camera,
                        threads,
                        needed.coarse,
                        needed.fine,
                        &synthetic_frames);
        AddSplatTargets(
            splat, splat_from_world, camera, threads, needed.coarse, false, &real_frames);
      }
    }
    MapAdaptOptions options;
    options.mode = mode;
    summary =
        regressor.Adapt(real_frames, synthetic_frames, options, args.training.options, args.model)
            .head;
  }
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
  command
      ->add_option("--adapt",
                   args->adapt,
                   "map-relative: what the synthetic frames reach: head (the pose head on the "
                   "frozen maps), frames (also the frames the maps are refined against) or map "
                   "(also the scene-coordinate network); frames and map need --splat")
      ->capture_default_str();
  args->splat.Add(command, /*required=*/false);
  command->add_option("--camera",
                      args->camera,
                      "--adapt frames|map: camera.json, checked against the model's own camera "
                      "(default: the model's)");
  args->training.Add(command, FinetuneDefaults());
  command->add_option("--out", args->out, "fine-tuned model file to write (.pt)")->required();
  command->callback([args] { RunFinetune(*args); });
}

}  // namespace

PC_REGISTER_COMMAND("finetune", SetUpFinetune);

}  // namespace posecompass
