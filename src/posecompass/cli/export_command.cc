// posecompass export: the augmented training set (real + synthetic) as a
// 7-Scenes-style folder or in the DSAC*/ACE layout.
#include "posecompass/cli/cli_common.h"
#include "posecompass/cli/command_registry.h"
#include "posecompass/io/dataset_export.h"

namespace posecompass {
namespace {

struct ExportArguments {
  std::string data;
  std::string format = "auto";
  int test_every = DatasetOptions::kDefaultTestEvery;
  std::vector<std::string> synthetic;
  std::string layout = "ace";
  std::string camera;
  bool no_test = false;
  std::string out;
};

void RunExport(const ExportArguments& args) {
  ExportOptions options;
  options.layout = ParseExportLayout(args.layout);
  if (!args.camera.empty()) options.camera = ReadCamera(args.camera);
  DatasetOptions read;
  read.format = ParseDatasetFormat(args.format);
  read.test_every = args.test_every;
  read.Check();
  const Dataset train = ReadDataset(args.data, read);
  std::optional<Dataset> test;
  // A pose CSV is one split: its frames are all training frames.
  if (!args.no_test && train.format != DatasetFormat::kPoseCsv) {
    read.split = Split::kTest;
    test = ReadDataset(args.data, read);
  }
  std::vector<Dataset> synthetic;
  for (const std::string& folder : args.synthetic) synthetic.push_back(ReadDataset(folder));
  ExportDataset(train, synthetic, test, args.out, options);
}

void SetUpExport(CLI::App& app) {
  auto args = std::make_shared<ExportArguments>();
  CLI::App* command = app.add_subcommand(
      "export",
      "Write real + synthetic training frames as a 7-Scenes folder or the DSAC*/ACE layout");
  command->add_option("--data", args->data, "real dataset (its train and test splits are exported)")
      ->required();
  command
      ->add_option("--format",
                   args->format,
                   "dataset format: auto (from the path), 7scenes, cambridge, colmap, nerf, csv")
      ->check(CLI::IsMember(DatasetFormatNames()))
      ->capture_default_str();
  AddTestEveryOption(command, &args->test_every);
  command->add_option("--synthetic",
                      args->synthetic,
                      "synthetic dataset, e.g. a render folder with poses.csv (repeatable)");
  command
      ->add_option("--layout",
                   args->layout,
                   "7scenes (TrainSplit.txt, seq-XX/frame-XXXXXX.*) or ace (<split>/rgb, "
                   "poses, calibration)")
      ->check(CLI::IsMember({"7scenes", "ace"}))
      ->capture_default_str();
  command->add_option("--camera",
                      args->camera,
                      "camera.json for datasets without intrinsics (the ACE focal length)");
  command->add_flag("--no-test", args->no_test, "leave the real test split out");
  command->add_option("--out", args->out, "output folder")->required();
  command->callback([args] { RunExport(*args); });
}

}  // namespace

PC_REGISTER_COMMAND("export", SetUpExport);

}  // namespace posecompass
