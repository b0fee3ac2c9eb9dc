#include "posecompass/regressor/map_relative/coordinate_source.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <random>

#include "posecompass/regressor/common/torch_training.h"
#include "posecompass/regressor/map_relative/map_network.h"
#include "posecompass/regressor/map_relative/patch_index.h"
#include "posecompass/util/error.h"
#include "posecompass/util/stopwatch.h"

namespace posecompass::internal {
namespace {

constexpr int kSourceBatch = 64;  // images per forward pass
const std::vector<double> kImageMean{0.485, 0.456, 0.406};
const std::vector<double> kImageStd{0.229, 0.224, 0.225};

// The scene-coordinate network: `options.epochs` over the images, then
// CellRefineOptions' refit of the output layers per valid cell.
class NetworkSource : public CoordinateMapSource {
 public:
  explicit NetworkSource(const MapModelInfo& info)
      : frame_(info.frame),
        cols_(info.coordinates.cols()),
        rows_(info.coordinates.rows()),
        net_(info.coordinates.width) {}

  TrainSummary Fit(const ImageCache& images,
                   const std::vector<CoordinateMap>& targets,
                   const std::vector<CoordinateMap>& /*fine_targets*/,
                   const TrainOptions& options,
                   const CellRefineOptions& refine_options) override {
    const int64_t n = static_cast<int64_t>(images.size());
    const int rows = rows_;
    const int cols = cols_;
    torch::Tensor target = torch::zeros({n, 3, rows, cols}, torch::kFloat32);
    torch::Tensor mask = torch::zeros({n, 1, rows, cols}, torch::kFloat32);
    {
      auto t = target.accessor<float, 4>();
      auto m = mask.accessor<float, 4>();
      for (int64_t i = 0; i < n; ++i) {
        const CoordinateMap& map = targets[static_cast<size_t>(i)];
        PC_CHECK_INPUT(map.cols == cols && map.rows == rows,
                       "coordinate target {} is {}x{} cells, not {}x{}",
                       i,
                       map.cols,
                       map.rows,
                       cols,
                       rows);
        for (int r = 0; r < rows; ++r) {
          for (int c = 0; c < cols; ++c) {
            const size_t index = map.Index(c, r);
            if (map.valid[index] == 0) continue;
            const Eigen::Vector3d x =
                (map.points[index].cast<double>() - frame_.mean_t) / frame_.sigma_t;
            for (int k = 0; k < 3; ++k) t[i][k][r][c] = static_cast<float>(x[k]);
            m[i][0][r][c] = 1.0f;
          }
        }
      }
    }
    PC_CHECK_INPUT(mask.sum().item<double>() > 0,
                   "no valid cell in the coordinate targets (no depth?)");
    torch::set_num_threads(ResolveThreads(options.threads));
    torch::manual_seed(options.seed);
    std::mt19937_64 rng(options.seed);
    SceneCoordinateNet& net = net_;
    const long long steps_per_epoch = (n + options.batch_size - 1) / options.batch_size;
    CosineAdam optimizer(net->parameters(),
                         {.learning_rate = options.learning_rate,
                          .weight_decay = options.weight_decay,
                          .total_steps = steps_per_epoch * options.epochs});
    TrainSummary summary;
    const Stopwatch stopwatch;
    net->train();
    for (int epoch = 0; epoch < options.epochs; ++epoch) {
      const Stopwatch epoch_stopwatch;
      const std::vector<int> order = SeededPermutation(rng, static_cast<int>(n));
      EpochSummary epoch_summary;
      epoch_summary.epoch = epoch + 1;
      for (int64_t begin = 0; begin < n; begin += options.batch_size) {
        const std::vector<int> indices(
            order.begin() + begin,
            order.begin() + std::min<int64_t>(n, begin + options.batch_size));
        const JitterFactors jitter =
            options.augment ? DrawJitter(rng, indices.size(), options) : JitterFactors{};
        const torch::Tensor batch =
            MakeBatch(images, indices, kImageMean, kImageStd, options.augment ? &jitter : nullptr);
        const torch::Tensor index = torch::tensor(indices, torch::kInt64);
        const torch::Tensor m = mask.index_select(0, index);
        const torch::Tensor error =
            (net->forward(batch) - target.index_select(0, index)).norm(2, 1, true);
        const torch::Tensor loss = (error * m).sum() / m.sum().clamp_min(1.0);
        epoch_summary.loss +=
            optimizer.Step(loss) * static_cast<double>(indices.size()) / static_cast<double>(n);
      }
      epoch_summary.seconds = epoch_stopwatch.Seconds();
      spdlog::info(
          "coordinates epoch {}/{}: mean error {:.4f} sigma_t ({:.3f} m), {:.0f} images/s",
          epoch + 1,
          options.epochs,
          epoch_summary.loss,
          epoch_summary.loss * frame_.sigma_t,
          epoch_summary.seconds > 0 ? static_cast<double>(n) / epoch_summary.seconds : 0.0);
      summary.epochs.push_back(epoch_summary);
      summary.images += n;
    }
    net->eval();
    if (refine_options.epochs > 0) {
      const int refine_epochs = refine_options.epochs;
      const double refine_lr = refine_options.learning_rate;
      const int64_t refine_batch = refine_options.batch_cells;
      const Stopwatch refine_watch;
      std::vector<torch::Tensor> parts;
      {
        torch::NoGradGuard no_grad;
        for (int64_t begin = 0; begin < n; begin += kSourceBatch) {
          std::vector<int> indices;
          for (int64_t i = begin; i < std::min<int64_t>(n, begin + kSourceBatch); ++i) {
            indices.push_back(static_cast<int>(i));
          }
          parts.push_back(
              net->Features(MakeBatch(images, indices, kImageMean, kImageStd, nullptr)));
        }
      }
      const torch::Tensor features = torch::cat(parts, 0);
      const int64_t channels = features.size(1);
      const torch::Tensor valid = mask.permute({0, 2, 3, 1}).reshape({-1}).nonzero().squeeze(1);
      const torch::Tensor cells = features.permute({0, 2, 3, 1})
                                      .reshape({-1, channels})
                                      .index_select(0, valid)
                                      .view({-1, channels, 1, 1})
                                      .contiguous();
      const torch::Tensor cell_targets =
          target.permute({0, 2, 3, 1}).reshape({-1, 3}).index_select(0, valid).contiguous();
      const int64_t m = cells.size(0);
      CosineAdam refine(net->output_layers()->parameters(),
                        {.learning_rate = refine_lr,
                         .total_steps = (m + refine_batch - 1) / refine_batch * refine_epochs});
      double first_error = 0;
      double last_error = 0;
      for (int epoch = 0; epoch < refine_epochs; ++epoch) {
        const std::vector<int> order = SeededPermutation(rng, static_cast<int>(m));
        const torch::Tensor permutation = torch::tensor(order, torch::kInt64);
        double error_sum = 0;
        for (int64_t begin = 0; begin < m; begin += refine_batch) {
          const torch::Tensor index =
              permutation.slice(0, begin, std::min(m, begin + refine_batch));
          const torch::Tensor error = (net->Output(cells.index_select(0, index)).view({-1, 3}) -
                                       cell_targets.index_select(0, index))
                                          .norm(2, 1);
          error_sum += refine.Step(error.mean()) * static_cast<double>(index.size(0));
        }
        const double mean = error_sum / static_cast<double>(m);
        if (epoch == 0) first_error = mean;
        last_error = mean;
        spdlog::debug("coordinates refine epoch {}/{}: mean error {:.4f} sigma_t",
                      epoch + 1,
                      refine_epochs,
                      mean);
      }
      spdlog::info(
          "coordinates: output layers refit on {} cells for {} epochs, mean error {:.4f} -> "
          "{:.4f} sigma_t ({:.3f} m), {:.1f} s",
          m,
          refine_epochs,
          first_error,
          last_error,
          last_error * frame_.sigma_t,
          refine_watch.Seconds());
    }
    summary.seconds = stopwatch.Seconds();
    return summary;
  }

  // Whole batches of kSourceBatch images.
  size_t Skippable(size_t count) const override { return count / kSourceBatch * kSourceBatch; }

  std::vector<CoordinateMap> Predict(const ImageCache& images) const override {
    SceneCoordinateNet net = net_;  // a holder of the same module (forward is not const)
    torch::NoGradGuard no_grad;
    net->eval();
    const int n = static_cast<int>(images.size());
    std::vector<CoordinateMap> maps;
    maps.reserve(images.size());
    for (int start = 0; start < n; start += kSourceBatch) {
      std::vector<int> indices;
      for (int i = start; i < std::min(n, start + kSourceBatch); ++i) indices.push_back(i);
      const torch::Tensor out =
          net->forward(MakeBatch(images, indices, kImageMean, kImageStd, nullptr)).contiguous();
      const auto o = out.accessor<float, 4>();
      for (size_t k = 0; k < indices.size(); ++k) {
        CoordinateMap map;
        map.cols = cols_;
        map.rows = rows_;
        map.points.resize(static_cast<size_t>(map.cols) * map.rows);
        map.valid.assign(map.points.size(), 1);
        const int64_t b = static_cast<int64_t>(k);
        for (int r = 0; r < map.rows; ++r) {
          for (int c = 0; c < map.cols; ++c) {
            const Eigen::Vector3d x(o[b][0][r][c], o[b][1][r][c], o[b][2][r][c]);
            map.points[map.Index(c, r)] = (frame_.mean_t + frame_.sigma_t * x).cast<float>();
          }
        }
        maps.push_back(std::move(map));
      }
    }
    return maps;
  }

  std::vector<torch::serialize::OutputArchive> Save(
      torch::serialize::OutputArchive& archive) const override {
    std::vector<torch::serialize::OutputArchive> alive(1);
    net_->save(alive.front());
    archive.write("coordinates", alive.front());
    return alive;
  }

  void Load(torch::serialize::InputArchive& archive, const std::string& where) override {
    try {
      torch::serialize::InputArchive coordinates;
      archive.read("coordinates", coordinates);
      net_->load(coordinates);
    } catch (const c10::Error& e) {
      ThrowInputError("{}: the coordinate network's weights do not fit ({})",
                      where,
                      e.what_without_backtrace());
    }
    net_->eval();
  }

 private:
  MapFrame frame_;
  int cols_ = 0;
  int rows_ = 0;
  SceneCoordinateNet net_;
};

// The patch index (nothing trained; the options are checked but unused, and
// the fine targets, when given, refine its matches below a cell). A
// map-relative model file holds a coordinate network whatever its source, so
// this source keeps the untrained one Create drew and writes it too.
class PatchIndexSource : public CoordinateMapSource {
 public:
  explicit PatchIndexSource(const MapModelInfo& info) : network_(info) {}

  TrainSummary Fit(const ImageCache& images,
                   const std::vector<CoordinateMap>& targets,
                   const std::vector<CoordinateMap>& fine_targets,
                   const TrainOptions& options,
                   const CellRefineOptions& /*refine*/) override {
    // Build() checks the targets' grid and that some cell is valid.
    const Stopwatch index_watch;
    torch::set_num_threads(ResolveThreads(options.threads));
    index_ = PatchIndex::Build(images, targets, fine_targets);
    TrainSummary summary;
    summary.images = static_cast<long long>(images.size());
    summary.seconds = index_watch.Seconds();
    spdlog::info("coordinates: a patch index of {} cells from {} frames ({:.1f} s)",
                 index_.entries(),
                 images.size(),
                 summary.seconds);
    return summary;
  }

  std::vector<CoordinateMap> Predict(const ImageCache& images) const override {
    return index_.Query(images);
  }
  // The index searches the images that are not training frames in blocks of
  // its own: every image is kept (its training frames are only looked up).
  size_t Skippable(size_t) const override { return 0; }

  std::vector<torch::serialize::OutputArchive> Save(
      torch::serialize::OutputArchive& archive) const override {
    std::vector<torch::serialize::OutputArchive> alive = network_.Save(archive);
    torch::serialize::OutputArchive index;
    index_.Save(index);
    archive.write("patch_index", index);
    return alive;
  }

  void Load(torch::serialize::InputArchive& archive, const std::string& where) override {
    network_.Load(archive, where);
    torch::serialize::InputArchive index;
    try {
      archive.read("patch_index", index);
    } catch (const c10::Error&) {
      ThrowInputError("{}: a patch-index model without its patch index", where);
    }
    index_ = PatchIndex::Load(index, where);
  }

 private:
  NetworkSource network_;
  PatchIndex index_;
};

}  // namespace

std::unique_ptr<CoordinateMapSource> MakeCoordinateSource(const MapModelInfo& info) {
  if (info.coordinates.source == CoordinateSource::kPatchIndex) {
    return std::make_unique<PatchIndexSource>(info);
  }
  return std::make_unique<NetworkSource>(info);
}

}  // namespace posecompass::internal
