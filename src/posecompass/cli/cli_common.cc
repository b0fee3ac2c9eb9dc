#include "posecompass/cli/cli_common.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "posecompass/io/scene_units.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/util/error.h"

namespace posecompass {

void AddTestEveryOption(CLI::App* command, int* test_every) {
  command
      ->add_option("--test-every",
                   *test_every,
                   "datasets without a split of their own (COLMAP, transforms.json, a lone "
                   "transforms_train.json): every Nth frame (index % N == 0) is test, N >= 2")
      ->capture_default_str();
}

void DatasetArgument::Add(CLI::App* command,
                          const std::string& flag,
                          const std::string& description,
                          const std::string& default_split) {
  split = default_split;
  command->add_option(flag, path, description)->required();
  command
      ->add_option("--format",
                   format,
                   "dataset format: auto (from the path), 7scenes, cambridge, colmap, nerf, csv")
      ->check(CLI::IsMember(DatasetFormatNames()))
      ->capture_default_str();
  command->add_option("--split", split, "which split to read: train or test (not for a pose CSV)")
      ->check(CLI::IsMember({"train", "test"}))
      ->capture_default_str();
  AddTestEveryOption(command, &test_every);
}

DatasetOptions DatasetArgument::Options() const {
  DatasetOptions options;
  options.format = ParseDatasetFormat(format);
  options.split = ParseSplit(split);
  options.pinhole_images = pinhole_images;
  options.test_every = test_every;
  options.Check();
  return options;
}

Dataset DatasetArgument::Read() const {
  Dataset dataset = ReadDataset(path, Options());
  spdlog::info("{}: {} {} frames ({})",
               path,
               dataset.frames.size(),
               SplitName(dataset.split),
               DatasetFormatName(dataset.format));
  return dataset;
}

void ScaleArgument::Add(CLI::App* command, bool with_preset) {
  command->add_option("--metres-per-unit",
                      metres_per_unit,
                      "metres per unit of the dataset's coordinates (> 0); default: 1 for "
                      "metric formats (7scenes, cambridge, csv), else assumed from the preset's "
                      "typical scene extent");
  if (with_preset) {
    command
        ->add_option("--preset",
                     preset,
                     "indoor or outdoor: the typical scene extent an unstated scale of COLMAP / "
                     "NeRF data assumes (as candidates --preset)")
        ->check(CLI::IsMember(CandidatePresetNames()))
        ->capture_default_str();
  }
}

CandidatePreset ScaleArgument::Preset() const { return ParseCandidatePreset(preset, "--preset"); }

void ScaleArgument::Check() const {
  SceneScaleOptions options;
  options.metres_per_unit = metres_per_unit;
  options.Check();
}

namespace {

// Logs the scale; warns, naming --metres-per-unit, when it is assumed.
SceneScale Logged(const SceneScale& scale) {
  if (scale.Known()) {
    spdlog::debug("scene scale: {}", scale.Describe());
  } else {
    spdlog::warn("{}", scale.Warning());
    spdlog::info("scene scale: {}", scale.Describe());
  }
  return scale;
}

SceneScaleOptions ScaleOptions(const std::optional<double>& metres_per_unit,
                               CandidatePreset preset) {
  SceneScaleOptions options;
  options.metres_per_unit = metres_per_unit;
  options.typical_extent_m = TypicalExtentMetres(preset);
  return options;
}

}  // namespace

SceneScale ScaleArgument::Resolve(const Dataset& train, CandidatePreset rule_preset) const {
  return Logged(DatasetSceneScale(train, ScaleOptions(metres_per_unit, rule_preset)));
}

SceneScale ScaleArgument::Resolve(const std::vector<Pose>& train,
                                  bool metric,
                                  CandidatePreset rule_preset) const {
  return Logged(MakeSceneScale(train, metric, ScaleOptions(metres_per_unit, rule_preset)));
}

void SplatArgument::Add(CLI::App* command, bool required) {
  auto* option = command->add_option(
      "--splat", path, "3DGS scene: .ply (graphdeco or splat-transform layout), .splat or .spz");
  if (required) option->required();
  command->add_option("--splat-from-world",
                      splat_from_world,
                      "4x4 similarity file mapping dataset coordinates to the splat's frame");
  command->add_flag("--drop-invalid",
                    drop_invalid,
                    "skip Gaussians holding NaN/Inf instead of failing (and report how many)");
}

GaussianScene SplatArgument::ReadScene() const {
  SceneReadOptions options;
  options.drop_invalid = drop_invalid;
  SceneReadSummary summary;
  GaussianScene scene = posecompass::ReadScene(path, options, &summary);
  spdlog::info("{}: {} Gaussians, SH degree {}{}",
               path,
               scene.size(),
               scene.sh_degree,
               summary.dropped > 0 ? fmt::format(" ({} invalid dropped)", summary.dropped) : "");
  return scene;
}

Similarity SplatArgument::ReadSplatFromWorld() const {
  if (splat_from_world.empty()) return Similarity{};
  return ReadSimilarity(splat_from_world);
}

void CheckOutputPath(const std::filesystem::path& path, const std::string& flag) {
  const auto parent = path.parent_path();
  std::error_code ec;
  PC_CHECK_INPUT(parent.empty() || std::filesystem::is_directory(parent, ec),
                 "{} {}: folder {} does not exist",
                 flag,
                 path.string(),
                 parent.string());
}

}  // namespace posecompass
