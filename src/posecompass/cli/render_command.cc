// posecompass render: renders poses with the CPU 3DGS renderer into a folder
// that is itself a dataset (poses.csv with an image column, camera.json).
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "posecompass/cli/cli_common.h"
#include "posecompass/cli/command_registry.h"
#include "posecompass/io/dataset.h"
#include "posecompass/pipeline/render_poses.h"
#include "posecompass/ranking/score_table.h"
#include "posecompass/render/prepared_scene.h"
#include "posecompass/render/renderer.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/numbers.h"
#include "posecompass/util/progress.h"
#include "posecompass/util/statistics.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

struct RenderArguments {
  SplatArgument splat;
  DatasetArgument poses;
  std::string camera;
  std::string out;
  double scale = 0.0;
  int width = 0;
  int height = 0;
  std::string background = "0,0,0";
  bool npy = false;
  int threads = 0;
  bool no_images = false;
  std::string timing;
  std::string shard;
};

std::array<float, 3> ParseBackground(const std::string& text) {
  const std::vector<std::string_view> parts = SplitFields(text, ',');
  PC_CHECK_INPUT(
      parts.size() == 3, "--background: expected R,G,B (for example 1,1,1), got '{}'", text);
  std::array<float, 3> rgb{};
  for (int c = 0; c < 3; ++c) {
    const double value = ParseDoubleOrThrow(parts[c], "--background");
    PC_CHECK_INPUT(std::isfinite(value), "--background: '{}' is not a finite number", parts[c]);
    rgb[c] = static_cast<float>(value);
  }
  return rgb;
}

// The camera to render with: --camera or the dataset's own, then resized.
Intrinsics RenderCamera(const RenderArguments& args, const Dataset& dataset) {
  Intrinsics camera;
  if (!args.camera.empty()) {
    camera = ReadCamera(args.camera);
  } else {
    PC_CHECK_INPUT(dataset.intrinsics.has_value(),
                   "{}: the dataset carries no intrinsics; pass --camera (a camera.json or a "
                   "dataset with intrinsics)",
                   args.poses.path);
    camera = *dataset.intrinsics;
  }
  PC_CHECK_INPUT(args.scale == 0.0 || (args.width == 0 && args.height == 0),
                 "--scale and --width/--height exclude each other");
  PC_CHECK_INPUT(args.height == 0 || args.width > 0, "--height needs --width");
  if (args.scale != 0.0) {
    PC_CHECK_INPUT(std::isfinite(args.scale) && args.scale > 0.0,
                   "--scale must be positive (got {})",
                   args.scale);
    camera = camera.Scaled(args.scale);
  } else if (args.width > 0 && args.height > 0) {
    camera = camera.Resized(args.width, args.height);
  } else if (args.width > 0) {
    camera = camera.ScaledToWidth(args.width);
  }
  PC_CHECK_INPUT(args.width >= 0 && args.height >= 0, "--width and --height must be positive");
  camera.Check("render camera");
  return camera;
}

void WriteTiming(const fs::path& path,
                 const std::vector<std::string>& names,
                 const std::vector<RenderStats>& stats,
                 const Intrinsics& camera,
                 int threads,
                 size_t gaussians) {
  nlohmann::json frames = nlohmann::json::array();
  double total_ms = 0.0;
  std::uint64_t blends = 0;
  std::vector<double> ms;
  for (size_t i = 0; i < names.size(); ++i) {
    const RenderStats& s = stats[i];
    frames.push_back({{"name", names[i]},
                      {"ms", s.total_ms},
                      {"preprocess_ms", s.preprocess_ms},
                      {"sort_ms", s.sort_ms},
                      {"blend_ms", s.blend_ms},
                      {"blends", s.blends},
                      {"visible", s.visible}});
    total_ms += s.total_ms;
    blends += s.blends;
    ms.push_back(s.total_ms);
  }
  const double median = ms.empty() ? 0.0 : Median(ms);
  nlohmann::json summary = {
      {"frames", names.size()},
      {"width", camera.width},
      {"height", camera.height},
      {"threads", threads},
      {"gaussians", gaussians},
      {"total_ms", total_ms},
      {"mean_ms", names.empty() ? 0.0 : total_ms / static_cast<double>(names.size())},
      {"median_ms", median},
      {"blends", blends},
      {"blends_per_second", total_ms > 0 ? static_cast<double>(blends) / (total_ms / 1000.0) : 0.0},
  };
  const nlohmann::json json = {{"summary", summary}, {"frames", frames}};
  WriteFileAtomic(path, json.dump(2) + "\n");
}

void RunRender(const RenderArguments& args) {
  const std::array<float, 3> background = ParseBackground(args.background);
  PC_CHECK_INPUT(args.threads >= 0, "--threads must be >= 0 (got {})", args.threads);
  const Dataset dataset = args.poses.Read();
  const Intrinsics camera = RenderCamera(args, dataset);
  const Shard shard = args.shard.empty() ? Shard{} : ParseShard(args.shard);
  const size_t begin = shard.Begin(dataset.frames.size());
  const size_t end = shard.End(dataset.frames.size());
  if (!args.timing.empty()) CheckOutputPath(args.timing, "--timing");

  RenderPosesOptions options;
  options.write_images = !args.no_images;
  options.npy = args.npy;
  if (!args.shard.empty()) {
    options.table_name = fmt::format("poses.shard-{}-of-{}.csv", shard.index, shard.count);
  }
  std::vector<std::string> names;
  std::vector<Pose> poses;
  for (size_t i = begin; i < end; ++i) {
    names.push_back(dataset.frames[i].name);
    poses.push_back(dataset.frames[i].world_from_cam);
  }
  RenderImageFiles(names, options);  // bad names fail before the scene is read

  const GaussianScene scene = args.splat.ReadScene();
  const Similarity splat_from_world = args.splat.ReadSplatFromWorld();
  const PreparedScene prepared(scene);
  RenderOptions render_options;
  render_options.threads = args.threads;
  render_options.background = background;
  Renderer renderer(render_options);
  spdlog::info("render: {} frames [{}, {}) of {} at {}x{}, {} threads",
               poses.size(),
               begin,
               end,
               dataset.frames.size(),
               camera.width,
               camera.height,
               renderer.threads());
  const RenderPosesSummary summary =
      RenderPoses(&renderer, prepared, splat_from_world, names, poses, camera, args.out, options);
  if (!args.timing.empty()) {
    WriteTiming(args.timing, names, summary.stats, camera, renderer.threads(), prepared.size());
  }
  const double total_ms = summary.RenderMs();
  spdlog::info("render: {} frames, {:.2f} ms per frame (render only), {:.3g} blends/s; wrote {}",
               poses.size(),
               poses.empty() ? 0.0 : total_ms / static_cast<double>(poses.size()),
               total_ms > 0 ? static_cast<double>(summary.Blends()) / (total_ms / 1000.0) : 0.0,
               (fs::path(args.out) / options.table_name).string());
}
void SetUpRender(CLI::App& app) {
  auto* command = app.add_subcommand(
      "render", "Render poses with the CPU 3D Gaussian Splatting renderer into a dataset folder");
  auto args = std::make_shared<RenderArguments>();
  args->splat.Add(command, true);
  args->poses.Add(command, "--poses", "poses to render: a pose CSV or any dataset");
  command->add_option("--camera",
                      args->camera,
                      "camera.json ({width,height,fx,fy,cx,cy}) or a dataset with intrinsics; "
                      "default: the intrinsics of --poses");
  command->add_option("--out", args->out, "output folder")->required();
  command->add_option("--scale", args->scale, "scale the camera (focal lengths, centre, size)");
  command->add_option("--width",
                      args->width,
                      "render width in pixels (the height follows the aspect unless --height)");
  command->add_option("--height", args->height, "render height in pixels (with --width)");
  command
      ->add_option("--background",
                   args->background,
                   "background colour R,G,B added where the splat is transparent")
      ->capture_default_str();
  command->add_flag(
      "--npy",
      args->npy,
      "also write <name>.rgb.npy [H,W,3], .alpha.npy [H,W], .depth.npy [H,W] float32");
  command->add_option("--threads", args->threads, "worker threads (0: every core)")
      ->capture_default_str();
  command->add_flag("--no-images", args->no_images, "render without writing image files");
  command->add_option("--timing",
                      args->timing,
                      "write per-frame render times (without I/O) and blend counts as JSON");
  command->add_option("--shard",
                      args->shard,
                      "render only rows [floor((i-1)N/n), floor(iN/n)) of the N poses (i/n, "
                      "1-based); writes poses.shard-i-of-n.csv");
  command->callback([args] { RunRender(*args); });
}

}  // namespace

PC_REGISTER_COMMAND("render", SetUpRender);

}  // namespace posecompass
