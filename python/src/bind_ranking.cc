// Stages 1-2 of DESIGN §4-§5 and the evaluation: candidates, score, select,
// evaluate, and scores.csv / selected.csv writing.
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <charconv>
#include <chrono>
#include <limits>
#include <unordered_map>

#include "bindings.h"
#include "conversions.h"
#include "posecompass/candidates/candidates.h"
#include "posecompass/eval/evaluation.h"
#include "posecompass/geometry/similarity.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/observability/observability.h"
#include "posecompass/ranking/candidate_scores.h"
#include "posecompass/ranking/ranking.h"
#include "posecompass/ranking/score_table.h"
#include "posecompass/ranking/selection.h"
#include "posecompass/util/error.h"

namespace posecompass::python {
namespace {

constexpr const char* kRawKeys[kCriteria] = {"f_diff", "f_nov", "f_gs"};
constexpr const char* kNormalizedKeys[kCriteria] = {"q_diff", "q_nov", "q_gs"};

py::tuple Candidates(const py::object& train_poses,
                     int pool_size,
                     std::optional<int> per_pose,
                     const std::string& preset,
                     uint64_t seed,
                     std::optional<double> max_translation,
                     std::optional<double> max_rotation_deg,
                     std::optional<double> box_margin,
                     bool vectors) {
  const std::vector<Pose> training = PosesFromArray(train_poses, "train_poses");
  CandidatePoolOptions pool;
  pool.preset = ParseCandidatePreset(preset, "preset");
  pool.pool_size = pool_size;
  pool.per_pose = per_pose.value_or(0);
  pool.max_translation = max_translation;
  pool.max_rotation_deg = max_rotation_deg;
  pool.box_margin = box_margin;
  const CandidateOptions options = pool.Resolve(seed);
  options.Check();
  PC_CHECK_INPUT(!training.empty(), "train_poses: the training set is empty");
  std::vector<Candidate> pool_rows;
  {
    py::gil_scoped_release release;
    pool_rows = GenerateCandidates(training, options);
  }
  std::vector<Pose> poses;
  py::array_t<long long> source(static_cast<py::ssize_t>(pool_rows.size()));
  long long* sources = source.mutable_data();
  for (size_t i = 0; i < pool_rows.size(); ++i) {
    poses.push_back(pool_rows[i].world_from_cam);
    sources[i] = static_cast<long long>(pool_rows[i].source);
  }
  py::object array =
      vectors ? py::object(PosesToVectors(poses)) : py::object(PosesToMatrices(poses));
  return py::make_tuple(array, source);
}

py::object Column(const std::vector<std::optional<double>>& column) {
  if (column.empty() || !column.front()) return py::none();
  py::array_t<double> array(static_cast<py::ssize_t>(column.size()));
  double* data = array.mutable_data();
  const double missing = std::numeric_limits<double>::quiet_NaN();
  for (size_t i = 0; i < column.size(); ++i) data[i] = column[i].value_or(missing);
  return array;
}

// A list of Python strings; a value equal to the previous one shares its
// object (a pool's sources repeat in runs: one training frame's candidates).
// The C API directly: 10,000 names are common, and pybind11's item
// assignment costs about as much again as making the strings.
py::list StringList(const std::vector<std::string>& values) {
  py::list list(values.size());
  PyObject* previous = nullptr;
  for (size_t i = 0; i < values.size(); ++i) {
    if (i == 0 || values[i] != values[i - 1]) {
      previous = PyUnicode_DecodeUTF8(
          values[i].data(), static_cast<Py_ssize_t>(values[i].size()), "strict");
      if (previous == nullptr) throw py::error_already_set();
    } else {
      Py_INCREF(previous);
    }
    PyList_SET_ITEM(list.ptr(), static_cast<Py_ssize_t>(i), previous);  // steals the reference
  }
  return list;
}

py::dict TableToDict(const ScoreTable& table) {
  py::dict d;
  d["name"] = StringList(table.names);
  d["source"] = StringList(table.sources);
  // The poses as scores.csv holds them ([M, 7], exact); no [M, 4, 4] copy beside
  // them (pose_matrices() makes one): it was most of score()'s overhead.
  d["pose_vectors"] = PosesToVectors(table.poses);
  for (int c = 0; c < kCriteria; ++c) {
    d[kRawKeys[c]] = Column(table.raw[c]);
    d[kNormalizedKeys[c]] = Column(table.normalized[c]);
  }
  d["value"] =
      py::array_t<double>(static_cast<py::ssize_t>(table.value.size()), table.value.data());
  if (!table.rank.empty()) {
    d["rank"] =
        py::array_t<long long>(static_cast<py::ssize_t>(table.rank.size()), table.rank.data());
  }
  return d;
}

// The ScoreTable of a dict as TableToDict makes (pose_vectors preferred: exact).
ScoreTable TableFromDict(const py::dict& d) {
  for (const char* key : {"name", "source"}) {
    PC_CHECK_INPUT(d.contains(key), "scores: no key '{}' (expected the dict score() returns)", key);
  }
  ScoreTable table;
  table.names = d["name"].cast<std::vector<std::string>>();
  table.sources = d["source"].cast<std::vector<std::string>>();
  const char* pose_key = d.contains("pose_vectors") ? "pose_vectors" : "poses";
  PC_CHECK_INPUT(d.contains(pose_key), "scores: no key 'poses'");
  table.poses = PosesFromArray(d[pose_key], std::string("scores['") + pose_key + "']");
  const size_t n = table.names.size();
  PC_CHECK_INPUT(table.sources.size() == n && table.poses.size() == n,
                 "scores: {} names, {} sources and {} poses",
                 n,
                 table.sources.size(),
                 table.poses.size());
  const auto column = [&](const char* key, std::vector<std::optional<double>>* out) {
    out->assign(n, std::nullopt);
    if (!d.contains(key) || d[key].is_none()) return;
    const std::vector<double> values =
        FiniteVector(d[key], static_cast<long>(n), std::string("scores['") + key + "']");
    for (size_t i = 0; i < n; ++i) (*out)[i] = values[i];
  };
  for (int c = 0; c < kCriteria; ++c) {
    column(kRawKeys[c], &table.raw[c]);
    column(kNormalizedKeys[c], &table.normalized[c]);
  }
  if (d.contains("value") && !d["value"].is_none()) {
    table.value = FiniteVector(d["value"], static_cast<long>(n), "scores['value']");
  } else {
    table.value.assign(n, 1.0);
  }
  if (d.contains("rank") && !d["rank"].is_none()) {
    table.rank = d["rank"].cast<std::vector<long long>>();
    PC_CHECK_INPUT(
        table.rank.size() == n, "scores['rank']: {} values for {} rows", table.rank.size(), n);
  }
  return table;
}

// Names and sources of the candidate rows: cand-<i>-<m> as GenerateCandidates
// names them when `sources` (training indices) are given, else cand-<row>.
void NameRows(const std::optional<std::vector<long long>>& sources,
              const std::optional<std::vector<std::string>>& names,
              const std::optional<std::vector<std::string>>& train_names,
              size_t training,
              ScoreTable* table) {
  const size_t n = table->poses.size();
  if (sources) {
    PC_CHECK_INPUT(
        sources->size() == n, "sources: {} values for {} candidates", sources->size(), n);
  }
  if (train_names) {
    PC_CHECK_INPUT(train_names->size() == training,
                   "train_names: {} names for {} training poses",
                   train_names->size(),
                   training);
  }
  std::unordered_map<long long, int> draws;
  table->names.reserve(n);
  table->sources.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    std::string source;
    if (sources) {
      const long long s = (*sources)[i];
      PC_CHECK_INPUT(s >= 0 && static_cast<size_t>(s) < training,
                     "sources[{}]: {} is not a training index (0..{})",
                     i,
                     s,
                     training - 1);
      source = train_names ? (*train_names)[static_cast<size_t>(s)] : std::to_string(s);
      table->names.push_back(fmt::format("cand-{}-{}", s, draws[s]++));
    } else {
      // "cand-<i>" without a format call per row (10,000 rows are common).
      char buffer[32] = "cand-";
      const auto end = std::to_chars(buffer + 5, buffer + sizeof(buffer), i).ptr;
      table->names.emplace_back(buffer, end);
    }
    table->sources.push_back(source);
  }
  if (names) {
    PC_CHECK_INPUT(names->size() == n, "names: {} names for {} candidates", names->size(), n);
    table->names = *names;
  }
}

py::dict Score(const py::object& train_poses,
               const py::object& candidate_poses,
               const py::object& difficulty,
               const py::object& predictions,
               const std::shared_ptr<Splat>& splat,
               const py::object& camera,
               size_t knn,
               double lambda,
               std::optional<double> diff_bandwidth,
               const std::optional<std::vector<long long>>& sources,
               const std::optional<std::vector<std::string>>& names,
               const std::optional<std::vector<std::string>>& train_names,
               const py::object& splat_from_world,
               int scoring_width,
               int threads) {
  const std::vector<Pose> training = PosesFromArray(train_poses, "train_poses");
  PoseScoreOptions options;
  options.knn = knn;
  options.lambda = lambda;
  options.diff_bandwidth = diff_bandwidth;
  options.Check();
  PC_CHECK_INPUT(difficulty.is_none() || predictions.is_none(),
                 "score: give difficulty or predictions, not both");
  std::vector<std::optional<double>> errors;
  if (!predictions.is_none()) {
    const std::vector<Pose> predicted = PosesFromArray(predictions, "predictions");
    PC_CHECK_INPUT(predicted.size() == training.size(),
                   "predictions: {} poses for {} training poses",
                   predicted.size(),
                   training.size());
    errors = PredictionErrors(
        training, std::vector<std::optional<Pose>>(predicted.begin(), predicted.end()), lambda);
  } else if (!difficulty.is_none()) {
    const std::vector<double> values =
        FiniteVector(difficulty, static_cast<long>(training.size()), "difficulty");
    errors.assign(values.begin(), values.end());
  }
  ScoreTable table;
  table.poses = PosesFromArray(candidate_poses, "candidate_poses");
  NameRows(sources, names, train_names, training.size(), &table);
  PoseScoreSummary summary;
  const auto library_start = std::chrono::steady_clock::now();
  {
    py::gil_scoped_release release;
    summary = ScoreRows(training, errors, options, &table);
  }
  const double library_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - library_start).count();
  if (splat) {
    ObservabilityOptions gs;
    gs.scoring_width = scoring_width;
    gs.threads = threads;
    gs.Check();
    const Intrinsics intrinsics = CameraFromObject(camera);
    const Similarity from_world =
        splat_from_world.is_none() ? Similarity{}
                                   : ReadSimilarity(py::str(splat_from_world).cast<std::string>());
    const PreparedScene& prepared = splat->Prepared();
    std::vector<double> f_gs;
    {
      py::gil_scoped_release release;
      const ObservabilityScorer scorer(prepared, intrinsics, from_world, gs);
      for (const ObservabilityScore& s : scorer.ScoreAll(table.poses)) f_gs.push_back(s.f_gs);
    }
    SetObservabilityScores(f_gs, &table);
  } else {
    PC_CHECK_INPUT(camera.is_none(), "score: camera needs splat (for f_gs)");
  }
  py::dict d = TableToDict(table);
  py::dict s;
  s["training"] = summary.training;
  s["with_predictions"] = summary.with_predictions;
  s["sigma_t"] = summary.sigma_t;
  s["bandwidth"] = summary.bandwidth;
  // The library's f_diff + f_nov time inside this call (what the overhead
  // benchmark compares the whole call with).
  s["library_seconds"] = library_seconds;
  d["summary"] = s;
  return d;
}

py::object Select(const py::dict& scores,
                  long long k,
                  const std::string& strategy_name,
                  uint64_t seed,
                  double alpha,
                  double beta,
                  double gamma,
                  size_t max_per_source,
                  bool return_table,
                  double sigma_t,
                  double distance_lambda) {
  const ScoreTable table = TableFromDict(scores);
  const Strategy strategy = ParseStrategy(strategy_name, "strategy");
  PC_CHECK_INPUT(strategy != Strategy::kNone, "strategy 'none' selects nothing");
  PC_CHECK_INPUT(k >= 1, "k must be at least 1 (got {})", k);
  PC_CHECK_INPUT(static_cast<size_t>(k) <= table.size(),
                 "k = {} is more than the {} candidates",
                 k,
                 table.size());
  ValueOptions exponents;
  exponents.alpha = alpha;
  exponents.beta = beta;
  exponents.gamma = gamma;
  SelectOptions options =
      SelectOptions::ForStrategy(strategy, static_cast<size_t>(k), exponents, max_per_source, seed);
  if (options.diverse) {
    PC_CHECK_INPUT(sigma_t > 0,
                   "strategy 'posecompass-diverse' needs sigma_t > 0 (the training poses' sigma_t, "
                   "summary['sigma_t'] of score; got {})",
                   sigma_t);
    options.distance.sigma_t = sigma_t;
    options.distance.lambda = distance_lambda;
  }
  const Selection selection = SelectCandidates(table, options);
  std::unordered_map<std::string, long long> row_of;
  for (size_t i = 0; i < table.size(); ++i)
    row_of.emplace(table.names[i], static_cast<long long>(i));
  PC_CHECK_INPUT(row_of.size() == table.size(), "scores: candidate names are not unique");
  py::array_t<long long> indices(static_cast<py::ssize_t>(selection.selected.size()));
  for (size_t i = 0; i < selection.selected.size(); ++i) {
    indices.mutable_data()[i] = row_of.at(selection.selected.names[i]);
  }
  if (!return_table) return indices;
  return py::make_tuple(indices, TableToDict(selection.selected));
}

py::dict Evaluate(const py::object& gt_poses,
                  const py::object& predicted_poses,
                  const std::optional<std::vector<std::string>>& gt_names,
                  const std::optional<std::vector<std::string>>& predicted_names,
                  bool allow_missing) {
  const std::vector<Pose> gt = PosesFromArray(gt_poses, "gt_poses");
  const std::vector<Pose> predicted = PosesFromArray(predicted_poses, "predicted_poses");
  const auto names_of =
      [](const std::optional<std::vector<std::string>>& names, size_t n, const char* what) {
        if (!names) {
          std::vector<std::string> made;
          for (size_t i = 0; i < n; ++i) made.push_back(std::to_string(i));
          return made;
        }
        PC_CHECK_INPUT(names->size() == n, "{}: {} names for {} poses", what, names->size(), n);
        return *names;
      };
  PC_CHECK_INPUT(gt_names || predicted_names || gt.size() == predicted.size(),
                 "evaluate: {} predictions for {} ground-truth poses (pass names to match by name)",
                 predicted.size(),
                 gt.size());
  const std::vector<std::string> gt_list = names_of(gt_names, gt.size(), "gt_names");
  const std::vector<std::string> predicted_list =
      names_of(predicted_names, predicted.size(), "predicted_names");
  std::vector<Frame> frames(gt.size());
  for (size_t i = 0; i < gt.size(); ++i) frames[i] = Frame{gt_list[i], gt[i], {}};
  PoseTable table;
  for (size_t i = 0; i < predicted.size(); ++i) table.Add(predicted_list[i], predicted[i]);
  EvalOptions options;
  options.allow_missing_predictions = allow_missing;
  const EvalSummary summary = EvaluatePredictions(frames, table, options);
  py::dict d;
  d["count"] = summary.count;
  d["missing"] = summary.missing;
  d["median_translation_cm"] = summary.median_translation_cm;
  d["median_rotation_deg"] = summary.median_rotation_deg;
  d["mean_translation_cm"] = summary.mean_translation_cm;
  d["mean_rotation_deg"] = summary.mean_rotation_deg;
  py::dict recall;
  for (size_t i = 0; i < RecallThresholds().size(); ++i)
    recall[RecallThresholds()[i].key] = summary.recall[i];
  d["recall"] = recall;
  d["names"] = summary.names;
  d["translation_cm"] =
      py::array_t<double>(static_cast<py::ssize_t>(summary.count), summary.translation_cm.data());
  d["rotation_deg"] =
      py::array_t<double>(static_cast<py::ssize_t>(summary.count), summary.rotation_deg.data());
  d["report"] = summary.Report();
  return d;
}

}  // namespace

void BindRanking(py::module_& m) {
  m.def("candidates",
        &Candidates,
        py::arg("train_poses"),
        py::kw_only(),
        py::arg("pool_size") = 10000,
        py::arg("per_pose") = py::none(),
        py::arg("preset") = "indoor",
        py::arg("seed") = 0,
        py::arg("max_translation") = py::none(),
        py::arg("max_rotation_deg") = py::none(),
        py::arg("box_margin") = py::none(),
        py::arg("vectors") = false,
        "The candidate pool of DESIGN §4 (GenerateCandidates): M = ceil(pool_size / N)\n"
        "perturbations of every training pose (or per_pose), preset 'indoor' or 'outdoor'\n"
        "with dt (m), dr (deg) and box margin (m) overridable. Returns (poses, source):\n"
        "poses [M*N, 4, 4] world_from_cam (or [M*N, 7] tx..qz when vectors=True, the exact\n"
        "numbers candidates.csv holds) and source [M*N] int64, the training index of each.");
  m.def("score",
        &Score,
        py::arg("train_poses"),
        py::arg("candidate_poses"),
        py::kw_only(),
        py::arg("difficulty") = py::none(),
        py::arg("predictions") = py::none(),
        py::arg("splat") = nullptr,
        py::arg("camera") = py::none(),
        py::arg("knn") = 32,
        py::arg("lambda_") = 1.0,
        py::arg("diff_bandwidth") = py::none(),
        py::arg("sources") = py::none(),
        py::arg("names") = py::none(),
        py::arg("train_names") = py::none(),
        py::arg("splat_from_world") = py::none(),
        py::arg("scoring_width") = 160,
        py::arg("threads") = 0,
        "Scores candidates (DESIGN §5). difficulty: [N] errors e_j of the training frames in\n"
        "units of the hybrid distance d, or predictions: [N, 4, 4] / [N, 7] zero-shot\n"
        "predicted poses (e_j = d(pred_j, gt_j)); neither: no f_diff. splat and camera add\n"
        "f_gs. sources (training index per candidate) and train_names name the rows as\n"
        "candidates.csv does. Returns a dict: name, source, pose_vectors ([M, 7]), f_diff,\n"
        "f_nov, f_gs, q_diff, q_nov, q_gs (float64 [M] or None) and value [M], summary.");
  m.def("select",
        &Select,
        py::arg("scores"),
        py::arg("k"),
        py::kw_only(),
        py::arg("strategy") = "posecompass",
        py::arg("seed") = 0,
        py::arg("alpha") = 1.5,
        py::arg("beta") = 1.0,
        py::arg("gamma") = 2.0,
        py::arg("max_per_source") = 0,
        py::arg("return_table") = false,
        py::arg("sigma_t") = 0.0,
        py::arg("distance_lambda") = 1.0,
        "The K candidates a strategy chooses (SelectCandidates): 'posecompass' (top V),\n"
        "'random', 'diff', 'nov', 'gs', 'diff+nov', 'diff+gs', 'nov+gs', or\n"
        "'posecompass-diverse' (greedy by V, novelty against the poses already chosen;\n"
        "needs sigma_t of d, and distance_lambda, the angle weight). Returns the row\n"
        "indices into scores, best first; with return_table, also the selected rows as a\n"
        "scores dict with a rank column (selected.csv).");
  m.def("evaluate",
        &Evaluate,
        py::arg("gt_poses"),
        py::arg("predicted_poses"),
        py::kw_only(),
        py::arg("gt_names") = py::none(),
        py::arg("predicted_names") = py::none(),
        py::arg("allow_missing") = false,
        "Pose accuracy (DESIGN §7): median and mean translation (cm) and rotation (deg)\n"
        "errors and the recalls. Poses are matched by index, or by name when names are given.");
  m.def(
      "write_scores",
      [](const std::filesystem::path& path, const py::dict& scores) {
        WriteScoreTable(path, TableFromDict(scores));
      },
      py::arg("path"),
      py::arg("scores"),
      "Writes a scores dict as scores.csv (or selected.csv when it has a rank column)\n"
      "with the library's writer.");
}

}  // namespace posecompass::python
