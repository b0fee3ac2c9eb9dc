// The pose regressor's stages of `posecompass run` (DESIGN §7-§8), plugged
// into the pipeline through RunHooks when config.model.enabled:
//
//   baseline   -> models/baseline.pt (unless model.baseline is given),
//                 predictions/baseline.csv (the test split, no fine-tune);
//                 map-relative: models/baseline_maps.bin, every training and
//                 test frame's map and RANSAC-PnP pose (map_store.h), read by
//                 the head-only fine-tunes instead of computing them again
//   zero_shot  -> zero_shot.csv: out-of-fold predictions of the training
//                 frames (f_diff), when no predictions file is given
//   ... candidates, score, select, render ...
//   align      -> aligned/<strategy>/: the renders matched to the real frames
//   finetune-<label> (one stage per arm) -> models/<label>.pt,
//                 predictions/<label>.csv, finetune/<label>.json
//   ... eval (every label), report
//
// An arm is one fine-tune from the same baseline with the same seed: a
// strategy (none: real frames only), a synthetic budget K and a real-data
// fraction, on aligned (or, with finetune.raw, also unaligned) renders. The
// oracle arms (oracle.enabled: oracle-splat, oracle) are arms of the same kind
// whose selection is the test poses: they flow through the same render,
// align, fine-tune, predict and eval stages under their own names.
#pragma once

#include <string>
#include <vector>

#include "posecompass/pipeline/run_config.h"
#include "posecompass/pipeline/run_pipeline.h"
#include "posecompass/regressor/common/regressor_options.h"

namespace posecompass {

struct FinetuneArm {
  std::string label;  // file-safe: e.g. "posecompass", "random-raw-k0.5-real0.2"
  Strategy strategy = Strategy::kNone;
  // The name of its selected/<source>.csv and renders/<source>/ (aligned/<source>/):
  // the strategy's name, or an oracle's (kOracleSplatArm, kOracleArm).
  std::string source = "none";
  bool aligned = true;  // trained on aligned/<strategy> (else on renders/<strategy>)
  double budget = 1.0;  // K as a fraction of select.k (or N); unused by none
  double real_fraction = 1.0;
};

// Every arm of a config, in run order: strategies (in config order), then real
// fractions, then budgets; the budget and fraction appear in the label only
// when the config lists more than one of them. Then the oracle arms, per real
// fraction, at the largest budget (they take every test pose up to its K).
std::vector<FinetuneArm> FinetuneArms(const RunConfig& config);

// The label of the baseline model's own predictions (no fine-tune).
inline constexpr const char* kBaselineLabel = "baseline";

// The regressor stages for `config` (empty hooks when config.model.enabled is false).
RunHooks RegressorHooks(const RunConfig& config);

// RunPipeline with the regressor stages.
PipelineSummary RunExperiment(const RunConfig& config, const PipelineOptions& options = {});

// The training options of every arm's head fine-tune (config.finetune, the run's seed).
TrainOptions FinetuneTraining(const RunConfig& config);

// The seeded subset of `count` real frames a fraction keeps (sorted indices),
// the same for every strategy.
std::vector<int> RealSubset(size_t count, double fraction, uint64_t seed);

}  // namespace posecompass
