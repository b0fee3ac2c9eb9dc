// posecompass align: syn2real alignment of a render folder against the real
// training images (DESIGN §6).
#include <spdlog/spdlog.h>

#include "posecompass/align/align_renders.h"
#include "posecompass/cli/cli_common.h"
#include "posecompass/cli/command_registry.h"

namespace posecompass {
namespace {

struct AlignArguments {
  std::string renders;
  DatasetArgument real;
  std::string method = "reinhard";
  AlignOptions options;
  std::string model, camera;
  SplatArgument splat;
  std::string out;
};

void RunAlign(const AlignArguments& args) {
  AlignOptions options = args.options;
  options.method = ParseAlignMethod(args.method);
  options.model = args.model;
  options.splat = args.splat.path;
  options.splat_from_world = args.splat.splat_from_world;
  options.drop_invalid = args.splat.drop_invalid;
  options.camera = args.camera;
  options.Check();
  const Dataset real = args.real.Read();
  AlignRenderFolder(args.renders, real, args.out, options);
}

void SetUpAlign(CLI::App& app) {
  auto args = std::make_shared<AlignArguments>();
  CLI::App* command =
      app.add_subcommand("align", "Align renders to the look of the real images (syn2real)");
  command->add_option("--renders", args->renders, "render folder (poses.csv with an image column)")
      ->required()
      ->check(CLI::ExistingDirectory);
  args->real.Add(command, "--real", "real dataset whose training images set the look", "train");
  command
      ->add_option(
          "--method",
          args->method,
          "none, reinhard (Lab mean/std), histogram (per channel), learned (CNN trained "
          "on this scene; needs --splat and --camera) or model (TorchScript; needs --model)")
      ->check(CLI::IsMember(AlignMethodNames()))
      ->capture_default_str();
  command->add_option("--model",
                      args->model,
                      "TorchScript module forward(render, real) -> aligned, [1,3,H,W] in [0,1]");
  args->splat.Add(command, /*required=*/false);
  command->add_option(
      "--camera", args->camera, "learned: camera.json or a dataset with intrinsics");
  command
      ->add_option("--lambda",
                   args->options.lambda,
                   "rotation weight (per radian) of the nearest-real hybrid distance")
      ->capture_default_str();
  command
      ->add_option("--max-pairs",
                   args->options.max_pairs,
                   "learned: training poses rendered (evenly spaced)")
      ->capture_default_str();
  command->add_option("--learned-steps", args->options.learned.steps, "learned: Adam steps")
      ->capture_default_str();
  command
      ->add_option(
          "--seed", args->options.learned.seed, "learned: seed of initialisation and crops")
      ->capture_default_str();
  command
      ->add_option("--threads",
                   args->options.learned.threads,
                   "learned/model: libtorch threads and render threads (0 = all cores)")
      ->capture_default_str();
  command
      ->add_option(
          "--out", args->out, "output render folder (aligned PNGs, poses.csv, alignment.json)")
      ->required();
  command->callback([args] { RunAlign(*args); });
}

}  // namespace

PC_REGISTER_COMMAND("align", SetUpAlign);

}  // namespace posecompass
