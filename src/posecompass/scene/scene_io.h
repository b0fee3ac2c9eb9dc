// Reading and writing 3DGS scene files: PLY (binary little-endian and ASCII,
// graphdeco-inria and splat-transform layouts), antimatter15 .splat and Niantic
// .spz (DESIGN §6).
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "posecompass/scene/gaussians.h"

namespace posecompass {

enum class SceneFormat { kAuto, kPly, kSplat, kSpz };

// "auto", "ply", "splat", "spz".
std::string_view SceneFormatName(SceneFormat format);
// Inverse of SceneFormatName; throws InputError naming `where` for anything else.
SceneFormat ParseSceneFormat(std::string_view name, std::string_view where = "scene format");

struct SceneReadOptions {
  SceneFormat format = SceneFormat::kAuto;  // kAuto: from the extension, then the magic bytes
  bool drop_invalid = false;                // skip Gaussians holding NaN/Inf instead of failing
};

struct SceneReadSummary {
  size_t gaussians = 0;  // Gaussians kept
  size_t dropped = 0;    // Gaussians skipped by drop_invalid
  SceneFormat format = SceneFormat::kAuto;
  std::vector<std::string> warnings;  // oddities that did not stop the read (also logged)
};

// Reads a scene; throws InputError naming the file and the vertex or header line
// for a truncated file, counts that lie, an unknown format, NaN anywhere, Inf
// anywhere but the opacity logit, or a property of the wrong type.
GaussianScene ReadScene(const std::filesystem::path& path,
                        const SceneReadOptions& options = {},
                        SceneReadSummary* summary = nullptr);

// Same as ReadScene on bytes already in memory; `name` stands for the file in
// messages and its extension takes part in format detection.
GaussianScene ReadSceneFromMemory(std::string_view bytes,
                                  std::string_view name,
                                  const SceneReadOptions& options = {},
                                  SceneReadSummary* summary = nullptr);

// The per-format readers behind ReadSceneFromMemory (options.format is ignored).
GaussianScene ReadPlyFromMemory(std::string_view bytes,
                                std::string_view name,
                                const SceneReadOptions& options = {},
                                SceneReadSummary* summary = nullptr);
GaussianScene ReadSplatFromMemory(std::string_view bytes,
                                  std::string_view name,
                                  const SceneReadOptions& options = {},
                                  SceneReadSummary* summary = nullptr);
GaussianScene ReadSpzFromMemory(std::string_view bytes,
                                std::string_view name,
                                const SceneReadOptions& options = {},
                                SceneReadSummary* summary = nullptr);

// Writes the graphdeco-inria binary PLY layout (x y z nx ny nz f_dc_0..2
// f_rest_* opacity scale_0..2 rot_0..3), atomically.
void WritePly(const std::filesystem::path& path, const GaussianScene& scene);

// The bytes WritePly writes. Throws InputError if the scene's arrays disagree in size.
std::string EncodePly(const GaussianScene& scene);

}  // namespace posecompass
