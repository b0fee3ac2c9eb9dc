// posecompass pretrain-head: pretrains the map-relative regressor's
// scene-agnostic pose head on procedural rooms (DESIGN §7) and writes it with
// a JSON record of the settings, the seed and the held-out error beside it.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <nlohmann/json.hpp>

#include "posecompass/cli/cli_common.h"
#include "posecompass/cli/command_registry.h"
#include "posecompass/regressor/map_relative/map_regressor.h"
#include "posecompass/util/files.h"

namespace posecompass {
namespace {

struct PretrainArguments {
  MapHeadOptions head;
  HeadPretrainOptions pretrain;
  std::string out;
  std::string command_line;
};

void RunPretrain(const PretrainArguments& args) {
  CheckOutputPath(args.out, "--out");
  args.head.Check();
  args.pretrain.Check();
  MapPoseHeadModel head = MapPoseHeadModel::Create(args.head, args.pretrain.seed);
  spdlog::info(
      "pretraining a {}x{}-cell pose head ({} layers, width {}, {:.1f} MFLOP per sample) for "
      "{} steps of {} samples",
      args.head.cols,
      args.head.rows,
      args.head.layers,
      args.head.width,
      args.head.FlopsPerSample() / 1e6,
      args.pretrain.steps,
      args.pretrain.batch_size);
  const PretrainSummary summary = head.Pretrain(args.pretrain);
  head.Save(args.out);
  const nlohmann::ordered_json record = {
      {"command", args.command_line},
      {"seed", args.pretrain.seed},
      {"steps", args.pretrain.steps},
      {"batch_size", args.pretrain.batch_size},
      {"samples_per_scene", args.pretrain.samples_per_scene},
      {"learning_rate", args.pretrain.learning_rate},
      {"threads", args.pretrain.threads},
      {"head",
       {{"cols", args.head.cols},
        {"rows", args.head.rows},
        {"width", args.head.width},
        {"layers", args.head.layers},
        {"heads", args.head.heads},
        {"solver_iterations", args.head.solver_iterations},
        {"flops_per_sample", args.head.FlopsPerSample()}}},
      {"samples", summary.samples},
      {"scenes", summary.scenes},
      {"seconds", summary.seconds},
      {"validation",
       {{"scenes", args.pretrain.validation_scenes},
        {"samples", summary.validation.samples},
        {"median_translation_sigma", summary.validation.median_translation_sigma},
        {"median_rotation_deg", summary.validation.median_rotation_deg}}}};
  WriteFileAtomic(args.out + ".json", record.dump(2) + "\n");
  spdlog::info(
      "pretrained on {} samples from {} scenes in {:.0f} s; held-out scenes: median {:.3f} "
      "sigma_t, "
      "{:.2f} deg; wrote {} and {}.json",
      summary.samples,
      summary.scenes,
      summary.seconds,
      summary.validation.median_translation_sigma,
      summary.validation.median_rotation_deg,
      args.out,
      args.out);
}

void SetUpPretrain(CLI::App& app) {
  auto args = std::make_shared<PretrainArguments>();
  CLI::App* command = app.add_subcommand(
      "pretrain-head", "Pretrain the map-relative regressor's pose head on procedural rooms");
  command
      ->add_option("--out", args->out, "head file to write (.pt; a .pt.json record goes beside it)")
      ->required();
  command->add_option("--steps", args->pretrain.steps, "optimiser steps")->capture_default_str();
  command->add_option("--batch-size", args->pretrain.batch_size, "samples per step")
      ->capture_default_str();
  command
      ->add_option(
          "--samples-per-scene", args->pretrain.samples_per_scene, "queries per generated room")
      ->capture_default_str();
  command
      ->add_option("--lr", args->pretrain.learning_rate, "Adam learning rate (cosine-decayed to 0)")
      ->capture_default_str();
  command
      ->add_option(
          "--validation-scenes", args->pretrain.validation_scenes, "held-out generated rooms")
      ->capture_default_str();
  command
      ->add_option("--validate-every", args->pretrain.validate_every, "steps between validations")
      ->capture_default_str();
  command
      ->add_option(
          "--seed", args->pretrain.seed, "seed of the rooms, the samples and the initialisation")
      ->capture_default_str();
  command->add_option("--threads", args->pretrain.threads, "libtorch threads (0 = all cores)")
      ->capture_default_str();
  command->add_option("--cols", args->head.cols, "cell grid width (input width / 8)")
      ->capture_default_str();
  command->add_option("--rows", args->head.rows, "cell grid height (input height / 8)")
      ->capture_default_str();
  command->add_option("--width", args->head.width, "token width")->capture_default_str();
  command->add_option("--layers", args->head.layers, "transformer layers")->capture_default_str();
  command->add_option("--heads", args->head.heads, "attention heads")->capture_default_str();
  command
      ->add_option(
          "--solver-iterations", args->head.solver_iterations, "re-weighted pooling rounds")
      ->capture_default_str();
  command->callback([args] {
    const HeadPretrainOptions& p = args->pretrain;
    const MapHeadOptions& h = args->head;
    args->command_line = fmt::format(
        "posecompass pretrain-head --out {} --steps {} --batch-size {} --samples-per-scene {} --lr "
        "{} "
        "--validation-scenes {} --seed {} --threads {} --cols {} --rows {} --width {} --layers {} "
        "--heads {} "
        "--solver-iterations {}",
        args->out,
        p.steps,
        p.batch_size,
        p.samples_per_scene,
        p.learning_rate,
        p.validation_scenes,
        p.seed,
        p.threads,
        h.cols,
        h.rows,
        h.width,
        h.layers,
        h.heads,
        h.solver_iterations);
    RunPretrain(*args);
  });
}

}  // namespace

PC_REGISTER_COMMAND("pretrain-head", SetUpPretrain);

}  // namespace posecompass
