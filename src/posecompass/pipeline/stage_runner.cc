#include "posecompass/pipeline/stage_runner.h"

#include <spdlog/spdlog.h>

#include <optional>
#include <set>

#include "posecompass/pipeline/content_hash.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/stopwatch.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

constexpr int kManifestVersion = 1;

fs::path ManifestPath(const fs::path& work) { return work / "manifest.json"; }

void WriteManifest(const fs::path& work, const Json& manifest) {
  WriteFileAtomic(ManifestPath(work), manifest.dump(2) + "\n");
}

Json HashInputs(const Stage& stage) {
  Json hashes = Json::object();
  for (const fs::path& input : stage.inputs) hashes[input.string()] = HashPath(input);
  return hashes;
}

// Why the stage must run; std::nullopt when it is up to date.
std::optional<std::string> RunReason(const Stage& stage,
                                     const Json& entry,
                                     const Json& hashes,
                                     const fs::path& work) {
  if (stage.always_run) return "always runs";
  if (entry.is_null()) return "not run before";
  if (!entry.value("done", false)) return "interrupted or failed before";
  if (entry.value("settings", Json()) != stage.settings) return "settings changed";
  if (entry.value("inputs", Json()) != hashes) return "inputs changed";
  for (const std::string& output : stage.outputs) {
    if (!fs::exists(work / output)) return "output " + output + " missing";
  }
  return std::nullopt;
}

void RemoveAll(const fs::path& path) {
  std::error_code ec;
  fs::remove_all(path, ec);
  if (ec) spdlog::warn("could not remove {}: {}", path.string(), ec.message());
}

// Moves each output from the staging folder into the work folder.
void PromoteOutputs(const Stage& stage, const StageContext& context) {
  for (const std::string& output : stage.outputs) {
    const fs::path from = context.staging / output;
    const fs::path to = context.work / output;
    PC_ASSERT(fs::exists(from), "stage {} did not write its output {}", stage.name, output);
    CreateDirectories(to.parent_path());
    std::error_code ec;
    if (fs::is_directory(to)) {
      // rename() cannot replace a non-empty folder: move the old one aside first.
      const fs::path old =
          context.work / ".trash" / (stage.name + "-" + fs::path(output).filename().string());
      RemoveAll(old);
      CreateDirectories(old.parent_path());
      fs::rename(to, old, ec);
      PC_CHECK_INPUT(!ec, "cannot move {} aside: {}", to.string(), ec.message());
      fs::rename(from, to, ec);
      PC_CHECK_INPUT(!ec, "cannot move {} into place: {}", to.string(), ec.message());
      RemoveAll(old);
    } else {
      if (fs::exists(to) && fs::is_directory(from) != fs::is_directory(to)) RemoveAll(to);
      fs::rename(from, to, ec);
      PC_CHECK_INPUT(!ec, "cannot move {} into place: {}", to.string(), ec.message());
    }
  }
}

void CheckStages(const std::vector<Stage>& stages, const PipelineOptions& options) {
  std::set<std::string> names;
  std::string list;
  for (const Stage& stage : stages) {
    PC_CHECK_INPUT(!stage.name.empty() && names.insert(stage.name).second,
                   "pipeline: stage name '{}' is empty or repeated",
                   stage.name);
    list += (list.empty() ? "" : ", ") + stage.name;
  }
  PC_CHECK_INPUT(options.from_stage.empty() || names.count(options.from_stage) > 0,
                 "--from: no stage named '{}' (stages: {})",
                 options.from_stage,
                 list);
}

}  // namespace

fs::path StageContext::Output(const std::string& relative) const {
  const fs::path path = staging / relative;
  CreateDirectories(path.parent_path());
  return path;
}

size_t PipelineSummary::Ran() const {
  size_t count = 0;
  for (const StageRecord& stage : stages) count += stage.outcome == StageOutcome::kRan ? 1 : 0;
  return count;
}

size_t PipelineSummary::Skipped() const { return stages.size() - Ran(); }

const StageRecord* PipelineSummary::Find(const std::string& name) const {
  for (const StageRecord& stage : stages) {
    if (stage.name == name) return &stage;
  }
  return nullptr;
}

Json ReadManifest(const fs::path& work) {
  const fs::path path = ManifestPath(work);
  if (!fs::exists(path)) return Json::object();
  Json manifest;
  try {
    manifest = Json::parse(ReadTextFile(path));
  } catch (const Json::exception& error) {
    ThrowInputError(
        "{}: not valid JSON ({}); delete it to start afresh", path.string(), error.what());
  }
  PC_CHECK_INPUT(manifest.is_object() && manifest.value("version", 0) == kManifestVersion,
                 "{}: not a version {} manifest; delete it to start afresh",
                 path.string(),
                 kManifestVersion);
  return manifest;
}

PipelineSummary RunStages(const fs::path& work,
                          const std::vector<Stage>& stages,
                          const PipelineOptions& options) {
  CheckStages(stages, options);
  const Stopwatch stopwatch;
  CreateDirectories(work);
  Json manifest = ReadManifest(work);
  manifest["version"] = kManifestVersion;
  if (!manifest.contains("stages")) manifest["stages"] = Json::object();
  PipelineSummary summary;
  bool forced = false;
  for (const Stage& stage : stages) {
    forced = forced || stage.name == options.from_stage;
    StageRecord record;
    record.name = stage.name;
    const Json hashes = HashInputs(stage);
    Json& entry = manifest["stages"][stage.name];
    const std::optional<std::string> reason =
        forced ? "forced by --from" : RunReason(stage, entry, hashes, work);
    if (!reason) {
      record.reason = "up to date";
      record.seconds = entry.value("seconds", 0.0);
      spdlog::info("stage {}: up to date, skipped", stage.name);
      summary.stages.push_back(record);
      continue;
    }
    record.reason = *reason;
    spdlog::info("stage {}: running ({})", stage.name, record.reason);
    if (entry.is_object()) {
      entry["done"] = false;
      WriteManifest(work, manifest);
    }
    StageContext context{work, work / ".staging" / stage.name};
    RemoveAll(context.staging);
    CreateDirectories(context.staging);
    const Stopwatch stage_stopwatch;
    try {
      stage.run(context);
      PromoteOutputs(stage, context);
    } catch (...) {
      RemoveAll(context.staging);
      throw;
    }
    RemoveAll(context.staging);
    record.seconds = stage_stopwatch.Seconds();
    record.outcome = StageOutcome::kRan;
    entry = Json{{"settings", stage.settings},
                 {"inputs", hashes},
                 {"outputs", stage.outputs},
                 {"seconds", record.seconds},
                 {"done", true}};
    WriteManifest(work, manifest);
    spdlog::info("stage {}: done in {:.2f} s", stage.name, record.seconds);
    summary.stages.push_back(record);
  }
  RemoveAll(work / ".staging");
  summary.seconds = stopwatch.Seconds();
  return summary;
}

}  // namespace posecompass
