// posecompass eval: pose accuracy of predictions against a dataset's ground
// truth; with the dataset's training split (or --train) also the split's
// test-to-train coverage and the errors binned by it (DESIGN §5).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <optional>
#include <unordered_map>

#include "posecompass/cli/cli_common.h"
#include "posecompass/cli/command_registry.h"
#include "posecompass/eval/coverage.h"
#include "posecompass/eval/evaluation.h"
#include "posecompass/io/scene_units.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"

namespace posecompass {
namespace {

struct EvalArguments {
  DatasetArgument gt;
  ScaleArgument scale;
  std::string predictions;
  std::string train;  // training poses for the coverage; empty: the ground truth's own split
  EvalOptions options;
  std::string json;
};

// The training poses to measure the test split against: --train's training
// split, else the evaluated dataset's own when it has one (not a pose CSV,
// and the evaluated split is the test split); none otherwise.
std::optional<std::vector<Pose>> TrainingPoses(const EvalArguments& args, const Dataset& truth) {
  if (!args.train.empty()) {
    DatasetOptions options;  // its training split, split like --gt's where it has none of its own
    options.test_every = args.gt.test_every;
    const Dataset train = ReadDataset(args.train, options);
    PC_CHECK_INPUT(!train.frames.empty(), "--train {}: no training frames", args.train);
    return train.Poses();
  }
  if (truth.format == DatasetFormat::kPoseCsv || truth.split != Split::kTest) return std::nullopt;
  DatasetOptions options = args.gt.Options();
  options.split = Split::kTrain;
  try {
    const Dataset train = ReadDataset(args.gt.path, options);
    if (!train.frames.empty()) return train.Poses();
  } catch (const InputError& error) {
    spdlog::warn("no test-to-train coverage: the training split could not be read ({})",
                 error.what());
  }
  return std::nullopt;
}

void RunEval(const EvalArguments& args) {
  if (!args.json.empty()) CheckOutputPath(args.json, "--json");
  args.scale.Check();
  const Dataset truth = args.gt.Read();
  const PoseTable predictions = ReadPoseTable(args.predictions);
  const std::optional<std::vector<Pose>> train = TrainingPoses(args, truth);
  // The errors are in the ground truth's units; the extent is the training
  // split's (the ground truth's own frames without one).
  EvalOptions options = args.options;
  options.scale = args.scale.Resolve(train && !train->empty() ? *train : truth.Poses(),
                                     IsMetricFormat(truth.format),
                                     args.scale.Preset());
  const SceneScale& scale = options.scale;
  const EvalSummary summary = EvaluatePredictions(truth.frames, predictions, options);
  if (summary.missing > 0) {
    spdlog::warn("{} ground-truth frames have no prediction; statistics are over the {} matched",
                 summary.missing,
                 summary.count);
  }
  fmt::print("{}\n", summary.Report());
  nlohmann::ordered_json json = summary.ToJson();
  if (train && !truth.frames.empty()) {
    const CoverageSummary coverage = TestToTrainCoverage(truth.Poses(), *train, scale);
    fmt::print("{}\n", coverage.Report());
    // The matched frames' errors against their distance to the training split.
    std::unordered_map<std::string, double> distance_of;
    for (size_t i = 0; i < truth.frames.size(); ++i) {
      distance_of[truth.frames[i].name] = coverage.frames[i].distance_m;
    }
    std::vector<double> distances;
    for (const std::string& name : summary.names) distances.push_back(distance_of.at(name));
    const std::vector<ErrorBin> bins =
        BinErrorsByDistance(distances, summary.translation_cm, summary.rotation_deg);
    fmt::print("error by distance to the nearest training pose (d_m, {}):\n{}\n",
               scale.Known() ? "metres" : "scene units",
               ErrorBinsReport(bins, scale));
    json["coverage"] = coverage.ToJson();
    json["error_by_coverage"] = {{"training", ErrorBinsJson(bins, scale)}};
  } else {
    spdlog::info("no training split to measure the test split against (--train gives one)");
  }
  if (!args.json.empty()) WriteFileAtomic(args.json, json.dump(2) + "\n");
}

void SetUpEval(CLI::App& app) {
  auto args = std::make_shared<EvalArguments>();
  CLI::App* command = app.add_subcommand("eval", "Median/mean pose errors and recalls");
  args->gt.Add(command, "--gt", "ground-truth dataset (folder or file)", "test");
  args->scale.Add(command, true);
  command->add_option("--predictions", args->predictions, "pose CSV of predictions")->required();
  command->add_flag("--allow-missing-predictions",
                    args->options.allow_missing_predictions,
                    "evaluate the matched frames when some have no prediction");
  command->add_option("--train",
                      args->train,
                      "training poses (a dataset's training split, or a pose CSV) for the "
                      "test-to-train coverage and the errors binned by it; default: the --gt "
                      "dataset's own training split when it has one");
  command->add_option("--json", args->json, "also write the figures as JSON");
  command->callback([args] { RunEval(*args); });
}

}  // namespace

PC_REGISTER_COMMAND("eval", SetUpEval);

}  // namespace posecompass
