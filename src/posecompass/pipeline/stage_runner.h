// A resumable stage runner for a work folder (DESIGN §8).
//
// Every stage writes its outputs into a private staging folder
// (WORK/.staging/<stage>/, same relative paths); when it returns, each output
// is renamed into place (a file in one rename; a folder by moving the old one
// aside first) and then the stage's manifest entry is written atomically to
// WORK/manifest.json. Before a stage starts its entry is marked not done, so a
// run killed at any point leaves every finished stage intact and the
// interrupted one is redone on the next run.
//
// A stage is skipped when its manifest entry is done, its settings JSON is the
// same, the content hashes of its inputs are the same and its outputs exist.
#pragma once

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace posecompass {

// What a running stage sees.
struct StageContext {
  std::filesystem::path work;     // the work folder (finished outputs of earlier stages)
  std::filesystem::path staging;  // this stage's staging folder

  // Where to write the output `relative` (inside the staging folder; its parent
  // folders are created).
  std::filesystem::path Output(const std::string& relative) const;
  // A finished file of an earlier stage: work / relative.
  std::filesystem::path Work(const std::string& relative) const { return work / relative; }
};

struct Stage {
  std::string name;                 // unique; what --from names
  nlohmann::ordered_json settings;  // everything but input contents that shapes the outputs
  std::vector<std::filesystem::path> inputs;  // files or folders hashed by content (paths as given)
  std::vector<std::string> outputs;           // files or folders, relative to the work folder
  bool always_run = false;                    // run even when nothing changed (cheap readers)
  std::function<void(const StageContext&)> run;
};

struct PipelineOptions {
  std::string
      from_stage;  // when set: this stage and every later one run whatever the manifest says
};

enum class StageOutcome { kRan, kSkipped };

struct StageRecord {
  std::string name;
  StageOutcome outcome = StageOutcome::kSkipped;
  std::string reason;    // why it ran ("settings changed", ...) or "up to date"
  double seconds = 0.0;  // of this run when it ran, else the manifest's seconds
};

struct PipelineSummary {
  std::vector<StageRecord> stages;  // in run order
  double seconds = 0.0;             // wall time of this run

  size_t Ran() const;
  size_t Skipped() const;
  const StageRecord* Find(const std::string& name) const;
};

// Runs the stages in order in `work` (created if missing). Throws InputError
// for an unknown from_stage or duplicate stage names; an exception from a stage
// propagates after its staging folder is removed (its entry stays not done).
PipelineSummary RunStages(const std::filesystem::path& work,
                          const std::vector<Stage>& stages,
                          const PipelineOptions& options = {});

// WORK/manifest.json, or an empty object when there is none:
// {"version": 1, "stages": {"<name>": {"settings", "inputs": {path: hash},
//  "outputs": [...], "seconds", "done"}}}.
nlohmann::ordered_json ReadManifest(const std::filesystem::path& work);

}  // namespace posecompass
