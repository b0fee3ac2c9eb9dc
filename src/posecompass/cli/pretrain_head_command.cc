// posecompass pretrain-head: pretrains the map-relative regressor's
// scene-agnostic pose head on procedural rooms (DESIGN §7) and writes it with
// a JSON record of the settings, the seed and the held-out error beside it.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <nlohmann/json.hpp>

#include "posecompass/cli/cli_common.h"
#include "posecompass/cli/command_registry.h"
#include "posecompass/regressor/map_relative/map_regressor.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/numbers.h"

namespace posecompass {
namespace {

struct PretrainArguments {
  MapHeadOptions head;
  HeadPretrainOptions pretrain;
  std::string kinds = "room";
  std::string rounds = std::string(HeadRoundsName(MapHeadOptions{}.rounds));
  std::string out;
  std::string command_line;
};

// "room,object" -> the kinds; one error line naming --kinds otherwise.
std::vector<SceneKind> ParseKinds(const std::string& text) {
  std::vector<SceneKind> kinds;
  for (const std::string_view field : SplitFields(text, ',')) {
    try {
      kinds.push_back(ParseSceneKind(std::string(field)));
    } catch (const InputError& e) {
      ThrowInputError("--kinds: {}", e.what());
    }
  }
  PC_CHECK_INPUT(!kinds.empty(), "--kinds: name at least one kind (room, object, street)");
  return kinds;
}

std::string KindNames(const std::vector<SceneKind>& kinds) {
  std::string names;
  for (const SceneKind kind : kinds)
    names += (names.empty() ? "" : ",") + std::string(SceneKindName(kind));
  return names;
}

void RunPretrain(const PretrainArguments& args) {
  CheckOutputPath(args.out, "--out");
  args.head.Check();
  args.pretrain.Check();
  MapPoseHeadModel head = MapPoseHeadModel::Create(args.head, args.pretrain.seed);
  spdlog::info(
      "pretraining a {}x{}-cell pose head ({} layers, width {}, {:.1f} MFLOP per sample) for "
      "{} steps of {} samples",
      args.head.cols,
      args.head.rows,
      args.head.layers,
      args.head.width,
      args.head.FlopsPerSample() / 1e6,
      args.pretrain.steps,
      args.pretrain.batch_size);
  const PretrainSummary summary = head.Pretrain(args.pretrain);
  head.Save(args.out);
  const nlohmann::ordered_json record = {
      {"command", args.command_line},
      {"seed", args.pretrain.seed},
      {"steps", args.pretrain.steps},
      {"batch_size", args.pretrain.batch_size},
      {"samples_per_scene", args.pretrain.samples_per_scene},
      {"learning_rate", args.pretrain.learning_rate},
      {"threads", args.pretrain.threads},
      {"kinds", KindNames(args.pretrain.kinds)},
      {"head",
       {{"cols", args.head.cols},
        {"rows", args.head.rows},
        {"width", args.head.width},
        {"layers", args.head.layers},
        {"heads", args.head.heads},
        {"solver_iterations", args.head.solver_iterations},
        {"rounds", std::string(HeadRoundsName(args.head.rounds))},
        {"flops_per_sample", args.head.FlopsPerSample()}}},
      {"samples", summary.samples},
      {"scenes", summary.scenes},
      {"seconds", summary.seconds},
      {"validation",
       {{"scenes", args.pretrain.validation_scenes},
        {"samples", summary.validation.samples},
        {"median_translation_sigma", summary.validation.median_translation_sigma},
        {"median_rotation_deg", summary.validation.median_rotation_deg}}}};
  WriteFileAtomic(args.out + ".json", record.dump(2) + "\n");
  spdlog::info(
      "pretrained on {} samples from {} scenes in {:.0f} s; held-out scenes: median {:.3f} "
      "sigma_t, "
      "{:.2f} deg; wrote {} and {}.json",
      summary.samples,
      summary.scenes,
      summary.seconds,
      summary.validation.median_translation_sigma,
      summary.validation.median_rotation_deg,
      args.out,
      args.out);
}

void SetUpPretrain(CLI::App& app) {
  auto args = std::make_shared<PretrainArguments>();
  CLI::App* command = app.add_subcommand(
      "pretrain-head", "Pretrain the map-relative regressor's pose head on procedural rooms");
  command
      ->add_option("--out", args->out, "head file to write (.pt; a .pt.json record goes beside it)")
      ->required();
  command->add_option("--steps", args->pretrain.steps, "optimiser steps")->capture_default_str();
  command->add_option("--batch-size", args->pretrain.batch_size, "samples per step")
      ->capture_default_str();
  command
      ->add_option(
          "--samples-per-scene", args->pretrain.samples_per_scene, "queries per generated room")
      ->capture_default_str();
  command
      ->add_option("--lr", args->pretrain.learning_rate, "Adam learning rate (cosine-decayed to 0)")
      ->capture_default_str();
  command
      ->add_option(
          "--validation-scenes", args->pretrain.validation_scenes, "held-out generated rooms")
      ->capture_default_str();
  command
      ->add_option("--validate-every", args->pretrain.validate_every, "steps between validations")
      ->capture_default_str();
  command
      ->add_option(
          "--seed", args->pretrain.seed, "seed of the rooms, the samples and the initialisation")
      ->capture_default_str();
  command->add_option("--threads", args->pretrain.threads, "libtorch threads (0 = all cores)")
      ->capture_default_str();
  command
      ->add_option("--kinds",
                   args->kinds,
                   "comma-separated kinds of generated scene, taken in turn: room, object "
                   "(cameras around a cluster of objects), street (buildings along a street)")
      ->capture_default_str();
  command->add_option("--cols", args->head.cols, "cell grid width (input width / 8)")
      ->capture_default_str();
  command->add_option("--rows", args->head.rows, "cell grid height (input height / 8)")
      ->capture_default_str();
  command->add_option("--width", args->head.width, "token width")->capture_default_str();
  command->add_option("--layers", args->head.layers, "transformer layers")->capture_default_str();
  command->add_option("--heads", args->head.heads, "attention heads")->capture_default_str();
  command
      ->add_option(
          "--solver-iterations", args->head.solver_iterations, "re-weighted pooling rounds")
      ->capture_default_str();
  command
      ->add_option("--rounds",
                   args->rounds,
                   "how the rounds solve for the camera centre: angle (each line weighed by its "
                   "point's inverse squared distance) or line (distances in scene units, as heads "
                   "written before the option)")
      ->check(CLI::IsMember({"angle", "line"}))
      ->capture_default_str();
  command->callback([args] {
    args->pretrain.kinds = ParseKinds(args->kinds);
    args->head.rounds = ParseHeadRounds(args->rounds, "--rounds");
    const HeadPretrainOptions& p = args->pretrain;
    const MapHeadOptions& h = args->head;
    args->command_line = fmt::format(
        "posecompass pretrain-head --out {} --steps {} --batch-size {} --samples-per-scene {} --lr "
        "{} "
        "--validation-scenes {} --seed {} --threads {} --cols {} --rows {} --width {} --layers {} "
        "--heads {} "
        "--solver-iterations {} --rounds {} --kinds {}",
        args->out,
        p.steps,
        p.batch_size,
        p.samples_per_scene,
        p.learning_rate,
        p.validation_scenes,
        p.seed,
        p.threads,
        h.cols,
        h.rows,
        h.width,
        h.layers,
        h.heads,
        h.solver_iterations,
        HeadRoundsName(h.rounds),
        KindNames(p.kinds));
    RunPretrain(*args);
  });
}

// posecompass diagnose-head: where a head's error comes from, per kind of
// held-out generated scene (DiagnoseHead), printed as a table.
struct DiagnoseArguments {
  std::string head = "models/map_head.pt";
  HeadPretrainOptions options;
  std::string kinds = "room,object,street";
  std::string rounds;  // empty: the head file's
  std::string grid;    // COLSxROWS; empty: the head's
  std::string json;
};

void RunDiagnose(DiagnoseArguments* args) {
  args->options.kinds = ParseKinds(args->kinds);
  if (!args->grid.empty()) {
    const size_t x = args->grid.find('x');
    PC_CHECK_INPUT(x != std::string::npos, "--grid {}: expected COLSxROWS, e.g. 23x13", args->grid);
    const long long cols =
        ParseIntOrThrow(std::string_view(args->grid).substr(0, x), "--grid cols");
    const long long rows =
        ParseIntOrThrow(std::string_view(args->grid).substr(x + 1), "--grid rows");
    PC_CHECK_INPUT(cols >= 2 && rows >= 2 && cols <= 512 && rows <= 512,
                   "--grid {}: each side must be in [2, 512]",
                   args->grid);
    args->options.validation_cols = static_cast<int>(cols);
    args->options.validation_rows = static_cast<int>(rows);
  }
  MapPoseHeadModel head = MapPoseHeadModel::Load(args->head);
  if (!args->rounds.empty()) head.SetRounds(ParseHeadRounds(args->rounds, "--rounds"));
  const std::vector<HeadDiagnosis> diagnoses = DiagnoseHead(head, args->options);
  const int cols =
      args->options.validation_cols > 0 ? args->options.validation_cols : head.options().cols;
  const int rows =
      args->options.validation_cols > 0 ? args->options.validation_rows : head.options().rows;
  fmt::print(
      "{} (rounds: {}; pretrained on {}x{} cells, read at {}x{}) on {} held-out scenes x {} "
      "queries per kind (seed {}); median errors in sigma_t / deg\n",
      args->head,
      HeadRoundsName(head.options().rounds),
      head.options().cols,
      head.options().rows,
      cols,
      rows,
      args->options.validation_scenes,
      args->options.validation_samples_per_scene,
      args->options.seed);
  fmt::print("{:<8} {:>15} {:>15} {:>15} {:>15} {:>8} {:>8} {:>8} {:>8} {:>7} {:>7}\n",
             "kind",
             "head",
             "ransac-pnp",
             "start",
             "supported",
             "pnp-ok",
             "start=pnp",
             "rounds-",
             "head-sup",
             "cells",
             "depth");
  nlohmann::ordered_json record = nlohmann::ordered_json::array();
  const auto cell = [](const HeadErrors& e) {
    return fmt::format("{:.3f} / {:.2f}", e.median_translation_sigma, e.median_rotation_deg);
  };
  const auto json = [](const HeadErrors& e) {
    return nlohmann::ordered_json{{"median_translation_sigma", e.median_translation_sigma},
                                  {"median_rotation_deg", e.median_rotation_deg},
                                  {"samples", e.samples}};
  };
  for (const HeadDiagnosis& d : diagnoses) {
    fmt::print(
        "{:<8} {:>15} {:>15} {:>15} {:>15} {:>8.2f} {:>8.2f} {:>8.2f} {:>8.2f} {:>7.0f} {:>7.2f}\n",
        SceneKindName(d.kind),
        cell(d.head),
        cell(d.pnp),
        cell(d.start),
        cell(d.supported),
        d.pnp_found,
        d.start_is_pnp,
        d.rounds_worse,
        d.supported_is_head,
        d.median_valid_cells,
        d.median_point_distance);
    record.push_back({{"kind", SceneKindName(d.kind)},
                      {"head", json(d.head)},
                      {"ransac_pnp", json(d.pnp)},
                      {"start", json(d.start)},
                      {"supported", json(d.supported)},
                      {"pnp_found", d.pnp_found},
                      {"start_is_pnp", d.start_is_pnp},
                      {"rounds_worse", d.rounds_worse},
                      {"supported_is_head", d.supported_is_head},
                      {"median_valid_cells", d.median_valid_cells},
                      {"median_point_distance_sigma", d.median_point_distance}});
  }
  fmt::print(
      "(start: the hypothesis the head's rounds began at; supported: the more supported of the "
      "head's and RANSAC-PnP's poses by the soft inlier count; pnp-ok: RANSAC-PnP found a pose; "
      "start=pnp: the rounds began at it; rounds-: the rounds ended farther from the truth than "
      "they began; head-sup: the head's pose was the more supported; cells: valid cells of a map; "
      "depth: median camera-to-point distance, sigma_t)\n");
  if (!args->json.empty()) {
    CheckOutputPath(args->json, "--json");
    WriteFileAtomic(args->json, record.dump(2) + "\n");
  }
}

void SetUpDiagnose(CLI::App& app) {
  auto args = std::make_shared<DiagnoseArguments>();
  args->options.validation_scenes = 64;
  args->options.validation_samples_per_scene = 8;
  CLI::App* command = app.add_subcommand(
      "diagnose-head",
      "Where a pose head's error comes from, on held-out generated scenes of each kind");
  command->add_option("--head", args->head, "head file (pretrain-head) or map-relative model")
      ->capture_default_str();
  command->add_option("--kinds", args->kinds, "comma-separated kinds: room, object, street")
      ->capture_default_str();
  command->add_option("--scenes", args->options.validation_scenes, "held-out scenes per kind")
      ->capture_default_str();
  command->add_option("--samples", args->options.validation_samples_per_scene, "queries per scene")
      ->capture_default_str();
  command
      ->add_option("--seed",
                   args->options.seed,
                   "the held-out scenes' seed (pretrain-head's: scenes it never trained on)")
      ->capture_default_str();
  command->add_option("--threads", args->options.threads, "libtorch threads (0 = all cores)")
      ->capture_default_str();
  command
      ->add_option("--rounds",
                   args->rounds,
                   "angle or line: solve the head's rounds so instead of as its file says")
      ->check(CLI::IsMember({"angle", "line"}));
  command->add_option("--grid",
                      args->grid,
                      "COLSxROWS: generate the held-out scenes at this cell grid (images of "
                      "8 px cells) instead of the head's, e.g. 23x13 for 16:9");
  command->add_option("--json", args->json, "also write the table as JSON here");
  command->callback([args] { RunDiagnose(args.get()); });
}

}  // namespace

PC_REGISTER_COMMAND("pretrain-head", SetUpPretrain);
PC_REGISTER_COMMAND("diagnose-head", SetUpDiagnose);

}  // namespace posecompass
