// posecompass candidates: the candidate pool of DESIGN §4.
#include <spdlog/spdlog.h>

#include "posecompass/candidates/candidates.h"
#include "posecompass/cli/cli_common.h"
#include "posecompass/cli/command_registry.h"
#include "posecompass/io/pose_table.h"

namespace posecompass {
namespace {

struct CandidatesArguments {
  DatasetArgument train;
  ScaleArgument scale;
  std::string preset = "indoor";
  CandidateOptions options;
  std::string out;
};

void RunCandidates(const CandidatesArguments& args, const CLI::App& command) {
  CheckOutputPath(args.out, "--out");
  args.scale.Check();
  const Dataset train = args.train.Read();
  // The preset gives dt, dr and the margin; flags given explicitly win.
  CandidatePoolOptions pool_options;
  pool_options.preset = ParseCandidatePreset(args.preset, "--preset");
  pool_options.pool_size = args.options.pool_size;
  pool_options.per_pose = args.options.per_pose;
  if (command.count("--max-translation"))
    pool_options.max_translation = args.options.max_translation;
  if (command.count("--max-rotation-deg")) {
    pool_options.max_rotation_deg = args.options.max_rotation_deg;
  }
  if (command.count("--box-margin")) pool_options.box_margin = args.options.box_margin;
  const SceneScale scale = args.scale.Resolve(train, pool_options.preset);
  const CandidateOptions options = pool_options.Resolve(args.options.seed, scale);
  const auto pool = GenerateCandidates(train.Poses(), options);
  WritePoseTable(args.out, CandidateTable(pool, train.Names()));
  if (scale.source == ScaleSource::kMetric) {
    spdlog::info(
        "wrote {} candidates ({} per training pose; dt {} m, dr {} deg, margin {} m) to {}",
        pool.size(),
        options.PerPose(train.frames.size()),
        options.max_translation,
        options.max_rotation_deg,
        options.box_margin,
        args.out);
  } else {
    // dt and the margin as drawn (scene units) and as the metres they stand for.
    spdlog::info(
        "wrote {} candidates ({} per training pose; dt {:.6g} units ({:.6g} m), dr {} deg, "
        "margin {:.6g} units ({:.6g} m); {}) to {}",
        pool.size(),
        options.PerPose(train.frames.size()),
        options.max_translation,
        scale.ToMetres(options.max_translation),
        options.max_rotation_deg,
        options.box_margin,
        scale.ToMetres(options.box_margin),
        scale.Describe(),
        args.out);
  }
}

void SetUpCandidates(CLI::App& app) {
  auto args = std::make_shared<CandidatesArguments>();
  CLI::App* command = app.add_subcommand(
      "candidates", "Draw the candidate pool: M perturbations of every training pose");
  args->train.Add(command, "--train", "training dataset (folder or file)");
  args->scale.Add(command);
  auto* pool =
      command
          ->add_option(
              "--pool-size", args->options.pool_size, "target pool size; M = ceil(pool-size / N)")
          ->capture_default_str();
  command->add_option("--per-pose", args->options.per_pose, "M candidates per training pose")
      ->excludes(pool);
  command
      ->add_option("--preset",
                   args->preset,
                   "indoor (0.20 m, 10 deg, margin 0.20 m) or outdoor (1.50 m, 4 deg, 1.0 m)")
      ->check(CLI::IsMember(CandidatePresetNames()))
      ->capture_default_str();
  command->add_option(
      "--max-translation",
      args->options.max_translation,
      "dt: each centre axis moves by U(-dt, dt), metres (default: from the preset)");
  command->add_option("--max-rotation-deg",
                      args->options.max_rotation_deg,
                      "dr: each Euler angle ~ U(-dr, dr), degrees (default: from the preset)");
  command->add_option("--box-margin",
                      args->options.box_margin,
                      "clamp centres to the training box grown by this, metres (default: preset)");
  command->add_option("--seed", args->options.seed, "random seed")->capture_default_str();
  command->add_option("--out", args->out, "output candidates.csv")->required();
  command->callback([args, command] { RunCandidates(*args, *command); });
}

}  // namespace

PC_REGISTER_COMMAND("candidates", SetUpCandidates);

}  // namespace posecompass
