// posecompass run CONFIG.json [--work DIR] [--from STAGE] [any config field as a flag]:
// the whole pipeline into a work folder, resumable (DESIGN §8, docs/pipeline.md).
#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <memory>

#include "posecompass/cli/command_registry.h"
#include "posecompass/experiment/regressor_stages.h"
#include "posecompass/pipeline/run_config.h"
#include "posecompass/pipeline/run_pipeline.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

struct RunArguments {
  std::string config;
  std::string from_stage;
  std::map<std::string, std::string> values;  // config key -> flag text
};

void Run(const RunArguments& args, const CLI::App& command) {
  // Every flag's value is checked first: a bad one is a bad command line
  // (exit status 2), a bad config file bad input (1).
  for (const ConfigField& field : RunConfigFields()) {
    if (command.count(field.flag) == 0) continue;
    try {
      nlohmann::json checked;
      SetConfigField(field, args.values.at(field.key), &checked);
    } catch (const InputError& error) {
      throw CLI::ValidationError(error.what(), CLI::ExitCodes::ValidationError);
    }
  }
  nlohmann::json config_json =
      args.config.empty() ? nlohmann::json::object() : ReadRunConfigJson(args.config);
  for (const ConfigField& field : RunConfigFields()) {
    if (command.count(field.flag) > 0) {
      SetConfigField(field, args.values.at(field.key), &config_json);
    }
  }
  const RunConfig config =
      ParseRunConfig(config_json, args.config.empty() ? std::string("flags") : args.config);
  PipelineOptions options;
  options.from_stage = args.from_stage;
  const PipelineSummary summary = RunExperiment(config, options);
  size_t width = 11;
  for (const StageRecord& stage : summary.stages) width = std::max(width, stage.name.size());
  for (const StageRecord& stage : summary.stages) {
    fmt::print("{:<{}} {:<8} {:>8.2f} s  {}\n",
               stage.name,
               width,
               stage.outcome == StageOutcome::kRan ? "ran" : "skipped",
               stage.seconds,
               stage.reason);
  }
  fmt::print("{} stages ran, {} skipped, {:.2f} s; outputs in {}\n",
             summary.Ran(),
             summary.Skipped(),
             summary.seconds,
             config.work.string());
}

// A field's default as --help shows it: "" for none (an empty path, an unset
// number, no labels), a list as its items joined by commas.
std::string DefaultText(const nlohmann::json& value) {
  if (value.is_null() || (value.is_string() && value.get<std::string>().empty()) ||
      (value.is_object() && value.empty())) {
    return "";
  }
  if (value.is_string()) return value.get<std::string>();
  if (!value.is_array()) return value.dump();
  std::string items;
  for (const nlohmann::json& item : value) {
    items +=
        (items.empty() ? "" : ",") + (item.is_string() ? item.get<std::string>() : item.dump());
  }
  return items;
}

void SetUpRun(CLI::App& app) {
  auto args = std::make_shared<RunArguments>();
  CLI::App* command = app.add_subcommand(
      "run",
      "Run the whole pipeline from a config into a work folder (reruns skip finished stages)");
  command
      ->add_option("config",
                   args->config,
                   "config JSON (docs/pipeline.md); paths in it are relative to its folder")
      ->type_name("PATH");
  command
      ->add_option("--from",
                   args->from_stage,
                   "rerun this stage and every later one (dataset, baseline, zero_shot, "
                   "candidates, score, select, render, align, finetune-<label>, eval, report)")
      ->type_name("STAGE");
  const RunConfig defaults;
  for (const ConfigField& field : RunConfigFields()) {
    const std::string default_text = DefaultText(field.get(defaults));
    command
        ->add_option(field.flag,
                     args->values[field.key],
                     fmt::format("{} (config '{}'{})",
                                 field.help,
                                 field.key,
                                 default_text.empty() ? "" : ", default " + default_text))
        ->type_name(field.value_type);
  }
  command->callback([args, command] { Run(*args, *command); });
}

}  // namespace

PC_REGISTER_COMMAND("run", SetUpRun);

}  // namespace posecompass
