// The layering check (STYLE 17): the modules a file includes are the modules
// its CMake target declares. CMake records every target's folder, sources and
// posecompass DEPS (cmake/PoseCompassModule.cmake); this reads that record,
// scans the folders' .h/.cc files for `#include "posecompass/<module>/..."`
// and reports each edge that the owning target does not declare, each
// declared module that no file of the target includes, each edge from a
// library in a nested folder up to the module of a folder that encloses it,
// and cycles between the modules' libraries. A module in a nested folder is
// named by its path with '_' for '/' (src/posecompass/regressor/common is the
// module regressor_common).
#pragma once

#include <filesystem>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace posecompass {

enum class TargetKind { kLibrary, kTest, kProgram };

// "library" / "test" / "program": the one place these names live.
TargetKind ParseTargetKind(std::string_view name);

// One CMake target as PoseCompassModule.cmake records it.
struct LayeringTarget {
  std::string name;  // e.g. posecompass_render, render_test
  TargetKind kind = TargetKind::kLibrary;
  std::string module;                          // module of its folder; "" outside src/posecompass
  std::filesystem::path folder;                // relative to the tree root
  std::vector<std::filesystem::path> sources;  // relative to the tree root
  std::set<std::string> deps;                  // posecompass modules in DEPS, without the prefix
};

// Reads {"targets": [{"name", "kind", "module", "folder", "sources", "deps"}]};
// throws InputError naming the file for anything else.
std::vector<LayeringTarget> ReadLayeringTargets(const std::filesystem::path& path);

// The modules named by the #include lines of a C++ file: of every
// `#include "posecompass/<folder>/<file>"` (or <...>) at the start of a line,
// <folder> with '_' for '/' ("posecompass/regressor/common/x.h" names
// regressor_common).
std::set<std::string> IncludedModules(std::string_view text);

struct LayeringReport {
  size_t files = 0;  // files scanned
  size_t edges = 0;  // (file, other module) pairs found
  // "<module>/<file> -> <other> (not in the DEPS of <target>)", sorted.
  std::vector<std::string> undeclared;
  // "<target>: DEPS name <module> but none of its files includes it", sorted.
  std::vector<std::string> unused;
  // "<module>/<file> -> <other> (<other>'s folder encloses this one; edges run
  // down only)" for a library file, sorted.
  std::vector<std::string> upward;
  // "a -> b -> a" for each cycle found between library modules.
  std::vector<std::string> cycles;

  bool ok() const {
    return undeclared.empty() && unused.empty() && upward.empty() && cycles.empty();
  }
  // Every problem, one a line.
  std::string Problems() const;
};

// Checks every .h/.cc directly inside each target's folder under `root`. A
// file belongs to the targets that list it in their sources; a header not
// listed belongs to the targets of the .cc with its stem, else (a name with
// "_test" in it) to its folder's tests, else to its folder's libraries. A .cc
// that no target lists is not built in this configuration and is skipped.
// Each file may include its own module and the owning target's DEPS.
LayeringReport CheckLayering(const std::filesystem::path& root,
                             const std::vector<LayeringTarget>& targets);

}  // namespace posecompass
