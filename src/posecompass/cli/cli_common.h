// Flags shared by several commands, bound to the library's option types.
#pragma once

#include <CLI/CLI.hpp>
#include <filesystem>
#include <string>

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

// Throws InputError unless the folder of `path` exists (checked before long work).
void CheckOutputPath(const std::filesystem::path& path, const std::string& flag);

}  // namespace posecompass
