// posecompass reconstruct: trains a 3DGS model of the scene on the CPU from a
// dataset's training frames (graphdeco-inria's recipe, DESIGN §6
// "Reconstruction"), with checkpoints it resumes from.
#include <spdlog/spdlog.h>

#include <filesystem>
#include <fstream>

#include "posecompass/cli/cli_common.h"
#include "posecompass/cli/command_registry.h"
#include "posecompass/io/dataset.h"
#include "posecompass/reconstruct/trainer.h"
#include "posecompass/reconstruct/views.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/stopwatch.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

struct ReconstructArguments {
  DatasetArgument data;
  std::string camera;
  std::string out;
  int width = 160;
  std::string init = "auto";
  InitOptions init_options;
  ReconstructOptions options;
  std::string checkpoint;
  int checkpoint_every = 500;
  bool eval = false;
  int eval_every = 0;
  std::string curve;
};

void RunReconstruct(const ReconstructArguments& args) {
  CheckOutputPath(args.out, "--out");
  args.options.Check();
  PC_CHECK_INPUT(args.checkpoint_every >= 0, "--checkpoint-every must be >= 0");
  InitOptions init = args.init_options;
  init.mode = ParseInitMode(args.init);
  init.seed = args.options.seed;
  Dataset dataset = args.data.Read();
  std::optional<Intrinsics> camera;
  if (!args.camera.empty()) {
    camera = ReadCamera(args.camera);
    dataset.intrinsics = camera;
  }
  PC_CHECK_INPUT(dataset.intrinsics.has_value(),
                 "{}: the dataset carries no intrinsics; pass --camera (a camera.json)",
                 args.data.path);
  const TrainingViews views = LoadTrainingViews(dataset, args.width);
  std::optional<TrainingViews> test;
  if (args.eval || args.eval_every > 0) {
    DatasetOptions test_options = args.data.Options();
    test_options.split = Split::kTest;
    Dataset test_dataset = ReadDataset(args.data.path, test_options);
    if (camera) test_dataset.intrinsics = camera;
    test = LoadTrainingViews(test_dataset, views.camera.width);
  }

  const fs::path checkpoint =
      args.checkpoint.empty() ? fs::path(args.out + ".checkpoint") : fs::path(args.checkpoint);
  const bool resume = fs::exists(checkpoint);
  std::string description = "from the checkpoint " + checkpoint.string();
  GaussianScene initial;
  if (resume) {
    // The real state comes from the checkpoint; one placeholder Gaussian.
    InitialPoints one;
    one.positions = {0.0f, 0.0f, 0.0f};
    one.colors = {0.5f, 0.5f, 0.5f};
    initial = GaussiansFromPoints(one, args.options.sh_degree);
  } else {
    initial = GaussiansFromPoints(ChooseInitialPoints(dataset, views, init, &description),
                                  args.options.sh_degree);
  }
  spdlog::info("reconstructing from {} training frames at {}x{}, {} iterations, start {}",
               views.images.size(),
               views.camera.width,
               views.camera.height,
               args.options.iterations,
               description);

  std::ofstream curve;
  if (!args.curve.empty()) {
    curve.open(args.curve, resume ? std::ios::app : std::ios::trunc);
    PC_CHECK_INPUT(curve.good(), "--curve: cannot write {}", args.curve);
    if (!resume) curve << "iteration,gaussians,test_psnr,test_ssim,seconds\n";
  }
  Stopwatch clock;
  TrainingRun run;
  run.checkpoint = checkpoint;
  run.checkpoint_every = args.checkpoint_every;
  run.on_iteration = [&](const IterationStats& stats, const Reconstruction& training) {
    if (!test || args.eval_every <= 0 || stats.iteration % args.eval_every != 0) return;
    const ViewQuality eval =
        EvaluateViews(training.scene(), *test, args.options.background, args.options.threads);
    spdlog::info(
        "iteration {}: test PSNR {:.2f} dB, SSIM {:.4f}", stats.iteration, eval.psnr, eval.ssim);
    if (curve.is_open()) {
      curve << stats.iteration << ',' << stats.gaussians << ',' << eval.psnr << ',' << eval.ssim
            << ',' << clock.Seconds() << '\n';
      curve.flush();
    }
  };
  Reconstruction::Timing t;
  const GaussianScene scene = RunReconstruction(views, initial, args.options, run, &t);
  WritePly(args.out, scene);
  spdlog::info(
      "wrote {} ({} Gaussians) in {:.1f} s: forward {:.1f} s, loss {:.1f} s, backward {:.1f} s, "
      "Adam {:.1f} s, density control {:.1f} s",
      args.out,
      scene.size(),
      clock.Seconds(),
      t.forward,
      t.loss,
      t.backward,
      t.optimizer,
      t.density);
  if (args.eval) {
    const ViewQuality eval =
        EvaluateViews(scene, *test, args.options.background, args.options.threads);
    fmt::print("test split: {} frames, PSNR {:.2f} dB, SSIM {:.4f}\n",
               test->images.size(),
               eval.psnr,
               eval.ssim);
  }
}

void SetUpReconstruct(CLI::App& app) {
  auto args = std::make_shared<ReconstructArguments>();
  CLI::App* command = app.add_subcommand(
      "reconstruct", "Train a 3DGS model of the scene on the CPU from the training frames");
  args->data.Add(command, "--data", "dataset with posed images (folder or file)", "train");
  args->data.pinhole_images = true;
  command->add_option(
      "--camera", args->camera, "camera.json of the images (default: the dataset's intrinsics)");
  command->add_option("--out", args->out, "PLY to write")->required();
  command
      ->add_option("--width",
                   args->width,
                   "training resolution: images and camera scaled to this width (0: as stored)")
      ->capture_default_str();
  command
      ->add_option(
          "--iterations", args->options.iterations, "training iterations (schedules scale with it)")
      ->capture_default_str();
  command
      ->add_option("--init",
                   args->init,
                   "auto (COLMAP points3D.txt or .bin, else depth images, else random with a "
                   "warning), points, depth or random")
      ->capture_default_str();
  command
      ->add_option("--random-points",
                   args->init_options.random_points,
                   "random: points drawn (depth: about this many)")
      ->capture_default_str();
  command
      ->add_option("--random-near",
                   args->init_options.random_near,
                   "random: nearest view depth, x the scene extent")
      ->capture_default_str();
  command
      ->add_option("--random-far",
                   args->init_options.random_far,
                   "random: farthest view depth, x the scene extent")
      ->capture_default_str();
  command->add_option("--max-gaussians", args->options.max_gaussians, "cap on the Gaussian count")
      ->capture_default_str();
  command->add_option("--sh-degree", args->options.sh_degree, "final SH degree (0..3)")
      ->capture_default_str();
  command->add_flag("--visible-adam",
                    args->options.visible_adam,
                    "step Adam only for the Gaussians visible in each iteration's view (faster; "
                    "graphdeco steps all)");
  command->add_option("--threads", args->options.threads, "worker threads (0: every core)")
      ->capture_default_str();
  command->add_option("--seed", args->options.seed, "random seed")->capture_default_str();
  command->add_option("--checkpoint",
                      args->checkpoint,
                      "checkpoint file (default: OUT.checkpoint); resumed when present");
  command
      ->add_option(
          "--checkpoint-every", args->checkpoint_every, "iterations between checkpoints (0: none)")
      ->capture_default_str();
  command->add_flag("--eval", args->eval, "print PSNR / SSIM on the test split at the end");
  command->add_option(
      "--eval-every", args->eval_every, "also evaluate on the test split every N iterations");
  command->add_option("--curve", args->curve, "CSV of the --eval-every evaluations");
  command->callback([args] { RunReconstruct(*args); });
}

}  // namespace

PC_REGISTER_COMMAND("reconstruct", SetUpReconstruct);

}  // namespace posecompass
