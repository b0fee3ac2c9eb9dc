// Flags shared by several commands, bound to the library's option types.
#pragma once

#include <CLI/CLI.hpp>

#include <filesystem>
#include <string>

#include "posecompass/io/dataset.h"

namespace posecompass {

// A dataset argument: the path flag plus --format and (optionally) --split.
struct DatasetArgument {
  std::string path;
  std::string format = "auto";
  std::string split = "train";

  // Adds `flag` (required), --format and --split to the command.
  void Add(CLI::App* command,
           const std::string& flag,
           const std::string& description,
           const std::string& default_split = "train");
  DatasetOptions Options() const;
  Dataset Read() const;
};

// Throws InputError unless the folder of `path` exists (checked before long work).
void CheckOutputPath(const std::filesystem::path& path, const std::string& flag);

}  // namespace posecompass
