// Flags shared by several commands, bound to the library's option types.
#pragma once

#include <CLI/CLI.hpp>
#include <filesystem>
#include <optional>
#include <string>

#include "posecompass/candidates/candidates.h"
#include "posecompass/geometry/scene_scale.h"
#include "posecompass/geometry/similarity.h"
#include "posecompass/io/dataset.h"
#include "posecompass/scene/gaussians.h"

namespace posecompass {

// --test-every N (DatasetOptions::test_every): the split of the formats
// without one of their own. Checked where the dataset is read (>= 2).
void AddTestEveryOption(CLI::App* command, int* test_every);

// A dataset argument: the path flag plus --format, --split and --test-every.
struct DatasetArgument {
  std::string path;
  std::string format = "auto";
  std::string split = "train";
  int test_every = DatasetOptions::kDefaultTestEvery;
  bool pinhole_images = false;  // DatasetOptions::pinhole_images

  // Adds `flag` (required), --format, --split and --test-every to the command.
  void Add(CLI::App* command,
           const std::string& flag,
           const std::string& description,
           const std::string& default_split = "train");
  DatasetOptions Options() const;
  Dataset Read() const;
};

// A 3DGS scene argument: --splat, --splat-from-world and --drop-invalid.
struct SplatArgument {
  std::string path;
  std::string splat_from_world;
  bool drop_invalid = false;

  // Adds the flags; `required` makes --splat mandatory.
  void Add(CLI::App* command, bool required);
  bool given() const { return !path.empty(); }
  // Reads the scene (logging its size) and the similarity (identity when not given).
  GaussianScene ReadScene() const;
  Similarity ReadSplatFromWorld() const;
};

// --metres-per-unit: the scale of a dataset's coordinates (DESIGN §3 "Units").
struct ScaleArgument {
  std::optional<double> metres_per_unit;  // SceneScaleOptions::metres_per_unit
  std::string preset = "indoor";          // with_preset: whose typical extent the rule assumes

  // Adds --metres-per-unit, and with `with_preset` a --preset for a command
  // that has none of its own (score, eval): indoor or outdoor scenes.
  void Add(CLI::App* command, bool with_preset = false);
  // The preset of --preset (with_preset).
  CandidatePreset Preset() const;
  // Throws InputError naming --metres-per-unit unless it is unset or > 0
  // (before any long work).
  void Check() const;
  // The training dataset's SceneScale; an unstated scale of a non-metric
  // dataset assumes the typical extent of `preset`'s scenes. Logs the scale,
  // and warns (naming --metres-per-unit) when it is assumed.
  SceneScale Resolve(const Dataset& train, CandidatePreset rule_preset) const;
  // The same for training poses of a dataset that is (or is not) metric.
  SceneScale Resolve(const std::vector<Pose>& train,
                     bool metric,
                     CandidatePreset rule_preset) const;
};

// Throws InputError unless the folder of `path` exists (checked before long work).
void CheckOutputPath(const std::filesystem::path& path, const std::string& flag);

}  // namespace posecompass
