#include "layering_check.h"

#include <fmt/format.h>

#include <algorithm>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <system_error>

#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/numbers.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

bool IsSourceFile(const fs::path& path) {
  return path.extension() == ".h" || path.extension() == ".cc";
}

// Test helpers (foo_test.cc, render_test_util.h, cli_test_fixture.h).
bool HasTestName(const fs::path& path) {
  return path.filename().string().find("_test") != std::string::npos;
}

// The .h/.cc files directly inside `folder`, sorted.
std::vector<fs::path> ListSourceFiles(const fs::path& folder) {
  std::error_code ec;
  std::vector<fs::path> files;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->is_regular_file(ec) && IsSourceFile(it->path())) files.push_back(it->path().filename());
  }
  PC_CHECK_INPUT(!ec, "{}: cannot list the folder ({})", folder.string(), ec.message());
  std::sort(files.begin(), files.end());
  return files;
}

// Canonical text of a cycle (its smallest module first), e.g. "a -> b -> a".
std::string CycleText(std::vector<std::string> cycle) {
  std::rotate(cycle.begin(), std::min_element(cycle.begin(), cycle.end()), cycle.end());
  cycle.push_back(cycle.front());
  std::string text;
  for (const std::string& module : cycle) text += (text.empty() ? "" : " -> ") + module;
  return text;
}

// Cycles in the graph of the library modules and their DEPS.
std::vector<std::string> FindCycles(const std::vector<LayeringTarget>& targets) {
  std::map<std::string, std::set<std::string>> graph;
  for (const LayeringTarget& target : targets) {
    if (target.kind == TargetKind::kLibrary && !target.module.empty()) {
      graph[target.module] = target.deps;
    }
  }
  enum class Mark { kNew, kOnStack, kDone };
  std::map<std::string, Mark> marks;
  std::vector<std::string> stack;
  std::set<std::string> cycles;
  std::function<void(const std::string&)> visit = [&](const std::string& module) {
    marks[module] = Mark::kOnStack;
    stack.push_back(module);
    for (const std::string& dep : graph[module]) {
      if (graph.count(dep) == 0) continue;
      if (marks[dep] == Mark::kOnStack) {
        const auto from = std::find(stack.begin(), stack.end(), dep);
        cycles.insert(CycleText(std::vector<std::string>(from, stack.end())));
      } else if (marks[dep] == Mark::kNew) {
        visit(dep);
      }
    }
    stack.pop_back();
    marks[module] = Mark::kDone;
  };
  for (const auto& [module, deps] : graph) {
    if (marks[module] == Mark::kNew) visit(module);
  }
  return {cycles.begin(), cycles.end()};
}

void SortUnique(std::vector<std::string>* lines) {
  std::sort(lines->begin(), lines->end());
  lines->erase(std::unique(lines->begin(), lines->end()), lines->end());
}

}  // namespace

TargetKind ParseTargetKind(std::string_view name) {
  if (name == "library") return TargetKind::kLibrary;
  if (name == "test") return TargetKind::kTest;
  if (name == "program") return TargetKind::kProgram;
  ThrowInputError("unknown target kind '{}' (expected library, test or program)", name);
}

std::vector<LayeringTarget> ReadLayeringTargets(const fs::path& path) {
  Json json;
  try {
    json = Json::parse(ReadTextFile(path));
  } catch (const Json::exception& error) {
    ThrowInputError("{}: not valid JSON ({})", path.string(), error.what());
  }
  PC_CHECK_INPUT(json.is_object() && json.contains("targets") && json["targets"].is_array(),
                 "{}: expected an object with a \"targets\" array",
                 path.string());
  std::vector<LayeringTarget> targets;
  for (const Json& entry : json["targets"]) {
    LayeringTarget target;
    try {
      target.name = entry.at("name").get<std::string>();
      target.kind = ParseTargetKind(entry.at("kind").get<std::string>());
      target.module = entry.at("module").get<std::string>();
      target.folder = entry.at("folder").get<std::string>();
      for (const Json& source : entry.at("sources")) {
        target.sources.push_back(fs::path(source.get<std::string>()).lexically_normal());
      }
      for (const Json& dep : entry.at("deps")) target.deps.insert(dep.get<std::string>());
    } catch (const Json::exception& error) {
      ThrowInputError("{}: target {}: {}", path.string(), targets.size() + 1, error.what());
    }
    targets.push_back(std::move(target));
  }
  return targets;
}

std::set<std::string> IncludedModules(std::string_view text) {
  constexpr std::string_view kPrefix = "posecompass/";
  std::set<std::string> modules;
  for (std::string_view line : SplitLines(text)) {
    line = Trim(line);
    if (!line.starts_with('#')) continue;
    line = Trim(line.substr(1));
    if (!line.starts_with("include")) continue;
    line = Trim(line.substr(std::string_view("include").size()));
    if (line.empty() || (line.front() != '"' && line.front() != '<')) continue;
    line.remove_prefix(1);
    if (!line.starts_with(kPrefix)) continue;
    line.remove_prefix(kPrefix.size());
    const size_t end = line.find_first_of("\">");
    const size_t slash = line.substr(0, end).rfind('/');
    if (slash != std::string_view::npos && slash > 0) {
      std::string module(line.substr(0, slash));
      std::replace(module.begin(), module.end(), '/', '_');
      modules.insert(std::move(module));
    }
  }
  return modules;
}

std::string LayeringReport::Problems() const {
  std::string text;
  for (const auto* lines : {&undeclared, &unused, &upward, &cycles}) {
    for (const std::string& line : *lines) text += line + "\n";
  }
  return text;
}

LayeringReport CheckLayering(const fs::path& root, const std::vector<LayeringTarget>& targets) {
  std::map<fs::path, std::vector<size_t>> listed_in;  // source -> the targets listing it
  std::map<fs::path, std::vector<size_t>> folders;    // folder -> its targets
  std::map<std::string, fs::path> module_folders;     // library module -> its folder
  for (size_t i = 0; i < targets.size(); ++i) {
    for (const fs::path& source : targets[i].sources) listed_in[source].push_back(i);
    folders[targets[i].folder.lexically_normal()].push_back(i);
    if (targets[i].kind == TargetKind::kLibrary && !targets[i].module.empty()) {
      module_folders[targets[i].module] = targets[i].folder.lexically_normal();
    }
  }
  // Whether `module` is a library whose folder strictly encloses `folder`.
  const auto encloses = [&](const std::string& module, const fs::path& folder) {
    const auto it = module_folders.find(module);
    if (it == module_folders.end() || it->second == folder) return false;
    const fs::path relative = folder.lexically_relative(it->second);
    return !relative.empty() && *relative.begin() != "..";
  };
  const auto owners = [&](const fs::path& file, const std::vector<size_t>& in_folder) {
    if (const auto it = listed_in.find(file); it != listed_in.end()) return it->second;
    if (file.extension() == ".cc") return std::vector<size_t>();  // not built here
    if (const auto it = listed_in.find(fs::path(file).replace_extension(".cc"));
        it != listed_in.end()) {
      return it->second;
    }
    const TargetKind kind = HasTestName(file) ? TargetKind::kTest : TargetKind::kLibrary;
    std::vector<size_t> of_kind;
    for (size_t i : in_folder) {
      if (targets[i].kind == kind) of_kind.push_back(i);
    }
    return of_kind;
  };

  LayeringReport report;
  std::vector<std::set<std::string>> included(targets.size());
  for (const auto& [folder, in_folder] : folders) {
    const std::string& own = targets[in_folder.front()].module;
    for (const fs::path& name : ListSourceFiles(root / folder)) {
      const fs::path file = folder / name;
      const std::vector<size_t> file_owners = owners(file, in_folder);
      if (file_owners.empty()) continue;
      ++report.files;
      const std::string shown = own.empty() ? file.generic_string() : own + "/" + name.string();
      for (const std::string& module : IncludedModules(ReadTextFile(root / file))) {
        if (module == own) continue;
        ++report.edges;
        for (size_t owner : file_owners) {
          included[owner].insert(module);
          if (targets[owner].kind == TargetKind::kLibrary && encloses(module, folder)) {
            report.upward.push_back(
                fmt::format("{} -> {} ({}'s folder encloses this one; edges run down only)",
                            shown,
                            module,
                            module));
          }
          if (targets[owner].deps.count(module) == 0) {
            report.undeclared.push_back(fmt::format(
                "{} -> {} (not in the DEPS of {})", shown, module, targets[owner].name));
          }
        }
      }
    }
  }
  for (size_t i = 0; i < targets.size(); ++i) {
    for (const std::string& dep : targets[i].deps) {
      if (dep != targets[i].module && included[i].count(dep) == 0) {
        report.unused.push_back(fmt::format(
            "{}: DEPS name {} but none of its files includes it", targets[i].name, dep));
      }
    }
  }
  report.cycles = FindCycles(targets);
  SortUnique(&report.undeclared);
  SortUnique(&report.unused);
  SortUnique(&report.upward);
  return report;
}

}  // namespace posecompass
