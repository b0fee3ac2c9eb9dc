// posecompass select: the top K candidates by V (or K at random, or the greedy
// diverse selection by V of DESIGN §5).
#include <spdlog/spdlog.h>

#include "posecompass/cli/cli_common.h"
#include "posecompass/cli/command_registry.h"
#include "posecompass/io/dataset.h"
#include "posecompass/ranking/ranking.h"
#include "posecompass/ranking/score_table.h"
#include "posecompass/ranking/selection.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

struct SelectArguments {
  std::string scores;
  long long k = 0;
  ValueOptions value;
  bool no_diff = false;
  bool no_nov = false;
  bool no_gs = false;
  bool random = false;
  bool diverse = false;
  std::string train;  // --diverse: the training poses (sigma_t of d)
  int test_every = DatasetOptions::kDefaultTestEvery;  // --train's split, where it has none
  double lambda = 1.0;                                 // --diverse: lambda of d
  size_t max_per_source = 0;
  uint64_t seed = 0;
  std::string out;
};

void RunSelect(SelectArguments args) {
  CheckOutputPath(args.out, "--out");
  args.value.use_diff = !args.no_diff;
  args.value.use_nov = !args.no_nov;
  args.value.use_gs = !args.no_gs;
  args.value.Check();
  DatasetOptions read;  // --train's
  read.test_every = args.test_every;
  read.Check();
  const ScoreTable table = ReadScoreTable(args.scores);
  PC_CHECK_INPUT(args.k >= 1, "--k must be at least 1 (got {})", args.k);
  PC_CHECK_INPUT(static_cast<size_t>(args.k) <= table.size(),
                 "--k {} is larger than the {} candidates in {}",
                 args.k,
                 table.size(),
                 args.scores);
  PC_CHECK_INPUT(!(args.random && args.diverse), "--random and --diverse exclude each other");
  SelectOptions options;
  options.k = static_cast<size_t>(args.k);
  options.random = args.random;
  options.diverse = args.diverse;
  if (args.diverse) {
    PC_CHECK_INPUT(!args.train.empty(),
                   "--diverse needs --train (the training poses give sigma_t of the distance)");
    options.distance.sigma_t = ComputeSigmaT(ReadDataset(args.train, read).Poses());
    options.distance.lambda = args.lambda;
  }
  options.value = args.value;
  options.max_per_source = args.max_per_source;
  options.seed = args.seed;
  const Selection selection = SelectCandidates(table, options);
  WriteScoreTable(args.out, selection.selected);
  spdlog::info("selected {} of {} candidates ({}) -> {}",
               options.k,
               table.size(),
               args.random ? "uniformly at random"
                           : std::string(args.diverse ? "diverse by V of " : "top V by ") +
                                 (selection.criteria.empty() ? "nothing" : selection.criteria),
               args.out);
}

void SetUpSelect(CLI::App& app) {
  auto args = std::make_shared<SelectArguments>();
  CLI::App* command = app.add_subcommand("select", "Keep the top K candidates by V");
  command->add_option("--scores", args->scores, "scores.csv from `score`")->required();
  command->add_option("--k", args->k, "how many candidates to keep")->required();
  command->add_option("--alpha", args->value.alpha, "exponent of q_diff")->capture_default_str();
  command->add_option("--beta", args->value.beta, "exponent of (1 + q_nov)")->capture_default_str();
  command->add_option("--gamma", args->value.gamma, "exponent of q_gs")->capture_default_str();
  command->add_flag("--no-diff", args->no_diff, "leave difficulty out of V (ablation)");
  command->add_flag("--no-nov", args->no_nov, "leave novelty out of V (ablation)");
  command->add_flag("--no-gs", args->no_gs, "leave observability out of V (ablation)");
  command->add_flag("--random", args->random, "pick K uniformly at random (the baseline)");
  command->add_option("--seed", args->seed, "seed of --random")->capture_default_str();
  command->add_flag("--diverse",
                    args->diverse,
                    "posecompass-diverse: pick greedily by V with the novelty measured against the "
                    "training poses and the poses already picked (needs --train); the value column "
                    "holds V at the step of each pick");
  command->add_option("--train",
                      args->train,
                      "--diverse: the training dataset or pose CSV the scores were made with (its "
                      "sigma_t scales the distance)");
  AddTestEveryOption(command, &args->test_every);
  command->add_option("--lambda", args->lambda, "--diverse: weight of the angle (per radian) in d")
      ->capture_default_str();
  command
      ->add_option("--max-per-source",
                   args->max_per_source,
                   "keep at most this many candidates of one training frame (0: no cap)")
      ->capture_default_str();
  command->add_option("--out", args->out, "output selected.csv")->required();
  command->callback([args] { RunSelect(*args); });
}

}  // namespace

PC_REGISTER_COMMAND("select", SetUpSelect);

}  // namespace posecompass
