// posecompass eval: pose accuracy of predictions against a dataset's ground truth.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "posecompass/cli/cli_common.h"
#include "posecompass/cli/command_registry.h"
#include "posecompass/eval/evaluation.h"
#include "posecompass/util/files.h"

namespace posecompass {
namespace {

struct EvalArguments {
  DatasetArgument gt;
  std::string predictions;
  EvalOptions options;
  std::string json;
};

void RunEval(const EvalArguments& args) {
  if (!args.json.empty()) CheckOutputPath(args.json, "--json");
  const Dataset truth = args.gt.Read();
  const PoseTable predictions = ReadPoseTable(args.predictions);
  const EvalSummary summary = EvaluatePredictions(truth.frames, predictions, args.options);
  if (summary.missing > 0) {
    spdlog::warn("{} ground-truth frames have no prediction; statistics are over the {} matched",
                 summary.missing,
                 summary.count);
  }
  fmt::print("{}\n", summary.Report());
  if (!args.json.empty()) WriteFileAtomic(args.json, summary.ToJson().dump(2) + "\n");
}

void SetUpEval(CLI::App& app) {
  auto args = std::make_shared<EvalArguments>();
  CLI::App* command = app.add_subcommand("eval", "Median/mean pose errors and recalls");
  args->gt.Add(command, "--gt", "ground-truth dataset (folder or file)", "test");
  command->add_option("--predictions", args->predictions, "pose CSV of predictions")->required();
  command->add_flag("--allow-missing-predictions",
                    args->options.allow_missing_predictions,
                    "evaluate the matched frames when some have no prediction");
  command->add_option("--json", args->json, "also write the figures as JSON");
  command->callback([args] { RunEval(*args); });
}

}  // namespace

PC_REGISTER_COMMAND("eval", SetUpEval);

}  // namespace posecompass
