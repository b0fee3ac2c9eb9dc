#include "posecompass/regressor/image/pose_regressor.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>

#include "posecompass/regressor/image/network.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/progress.h"
#include "posecompass/util/stopwatch.h"

namespace posecompass {

namespace fs = std::filesystem;
using internal::Backbone;
using internal::PoseHead;

namespace {

constexpr const char* kMetadataKey = "posecompass_regressor";
constexpr const char* kFormatName = "posecompass-regressor";
constexpr int kFormatVersion = 1;
constexpr int kPredictBatch = 64;

std::vector<double> ToVector(const std::array<double, 3>& values) {
  return {values.begin(), values.end()};
}

// The 6-D rotation (first two columns) of a rotation matrix.
std::array<float, 6> SixD(const Eigen::Matrix3d& rotation) {
  return {static_cast<float>(rotation(0, 0)),
          static_cast<float>(rotation(1, 0)),
          static_cast<float>(rotation(2, 0)),
          static_cast<float>(rotation(0, 1)),
          static_cast<float>(rotation(1, 1)),
          static_cast<float>(rotation(2, 1))};
}

// Targets for every pose: normalised translations [N, 3] and rotations [N, 3, 3].
std::pair<torch::Tensor, torch::Tensor> MakeTargets(const std::vector<Pose>& poses,
                                                    const ModelInfo& info) {
  const int64_t n = static_cast<int64_t>(poses.size());
  torch::Tensor translation = torch::empty({n, 3}, torch::kFloat32);
  torch::Tensor rotation = torch::empty({n, 3, 3}, torch::kFloat32);
  auto t = translation.accessor<float, 2>();
  auto r = rotation.accessor<float, 3>();
  for (int64_t i = 0; i < n; ++i) {
    const Pose& pose = poses[static_cast<size_t>(i)];
    const Eigen::Vector3d normalised = (pose.translation - info.translation_mean) / info.sigma_t;
    const Eigen::Matrix3d matrix = pose.RotationMatrix();
    for (int k = 0; k < 3; ++k) {
      t[i][k] = static_cast<float>(normalised[k]);
      for (int j = 0; j < 3; ++j) r[i][k][j] = static_cast<float>(matrix(k, j));
    }
  }
  return {translation, rotation};
}

void CheckImages(const ImageCache& images, const std::vector<Pose>* poses, const ModelInfo& info) {
  PC_CHECK_INPUT(images.size() > 0, "no images to train on or predict (empty dataset?)");
  PC_CHECK_INPUT(images.width == info.input_width && images.height == info.input_height,
                 "images are {}x{} but the model's input is {}x{}",
                 images.width,
                 images.height,
                 info.input_width,
                 info.input_height);
  if (poses != nullptr) {
    PC_CHECK_INPUT(
        poses->size() == images.size(), "{} images but {} poses", images.size(), poses->size());
  }
}

std::string MetadataJson(const ModelInfo& info) {
  nlohmann::json json;
  json["format"] = kFormatName;
  json["version"] = kFormatVersion;
  json["kind"] = "image";
  json["backbone"] = std::string(BackboneKindName(info.backbone));
  json["input_width"] = info.input_width;
  json["input_height"] = info.input_height;
  json["image_mean"] = info.image_mean;
  json["image_std"] = info.image_std;
  json["translation_mean"] = {
      info.translation_mean.x(), info.translation_mean.y(), info.translation_mean.z()};
  json["sigma_t"] = info.sigma_t;
  json["feature_dim"] = info.feature_dim;
  json["head_hidden"] = info.head_hidden;
  return json.dump();
}

ModelInfo ParseMetadata(const std::string& text, const fs::path& path) {
  ModelInfo info;
  try {
    const nlohmann::json json = nlohmann::json::parse(text);
    PC_CHECK_INPUT(
        json.at("format") == kFormatName, "{}: unsupported regressor model format", path.string());
    PC_CHECK_INPUT(json.contains("kind"),
                   "{}: the model names no kind (written by an older PoseCompass? retrain it)",
                   path.string());
    PC_CHECK_INPUT(json.at("kind") == "image",
                   "{}: a model of kind '{}', not 'image' (pass --regressor {})",
                   path.string(),
                   json.at("kind").get<std::string>(),
                   json.at("kind").get<std::string>());
    PC_CHECK_INPUT(json.at("version") == kFormatVersion,
                   "{}: unsupported regressor model version",
                   path.string());
    info.backbone = ParseBackboneKind(json.at("backbone").get<std::string>());
    info.input_width = json.at("input_width").get<int>();
    info.input_height = json.at("input_height").get<int>();
    info.image_mean = json.at("image_mean").get<std::array<double, 3>>();
    info.image_std = json.at("image_std").get<std::array<double, 3>>();
    const auto mean = json.at("translation_mean").get<std::array<double, 3>>();
    info.translation_mean = Eigen::Vector3d(mean[0], mean[1], mean[2]);
    info.sigma_t = json.at("sigma_t").get<double>();
    info.feature_dim = json.at("feature_dim").get<int>();
    info.head_hidden = json.at("head_hidden").get<int>();
  } catch (const nlohmann::json::exception& e) {
    ThrowInputError("{}: bad regressor metadata ({})", path.string(), e.what());
  }
  PC_CHECK_INPUT(info.input_width > 0 && info.input_height > 0 && info.sigma_t > 0 &&
                     info.feature_dim > 0 && info.head_hidden > 0,
                 "{}: bad regressor metadata (sizes must be positive)",
                 path.string());
  return info;
}

// Runs the backbone on a dummy batch to learn D; throws InputError for a bad output.
int ProbeFeatureDim(Backbone& backbone, const ModelInfo& info, const std::string& source) {
  torch::NoGradGuard no_grad;
  backbone.SetTraining(false);
  torch::Tensor features;
  try {
    features = backbone.Forward(torch::zeros({2, 3, info.input_height, info.input_width}));
  } catch (const c10::Error& e) {
    ThrowInputError("{}: the backbone fails on a [2, 3, {}, {}] batch ({})",
                    source,
                    info.input_height,
                    info.input_width,
                    e.what_without_backtrace());
  }
  PC_CHECK_INPUT(features.dim() == 2 && features.size(0) == 2 && features.size(1) > 0 &&
                     features.scalar_type() == torch::kFloat32,
                 "{}: the backbone maps [2, 3, {}, {}] to {} ({}); it must return float [B, D]",
                 source,
                 info.input_height,
                 info.input_width,
                 fmt::format("{}", fmt::join(features.sizes().vec(), "x")),
                 std::string(c10::toString(features.scalar_type())));
  return static_cast<int>(features.size(1));
}

}  // namespace

struct PoseRegressor::Impl {
  ModelInfo info;
  Backbone backbone;
  PoseHead head{nullptr};

  // Trains the whole network, or the head alone on a frozen backbone.
  TrainSummary Fit(const ImageCache& images,
                   const std::vector<Pose>& poses,
                   const TrainOptions& options,
                   bool head_only);
  // Features of every image under the frozen, eval-mode backbone: [N, D].
  torch::Tensor Features(const ImageCache& images);
};

PoseRegressor::PoseRegressor(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
PoseRegressor::PoseRegressor(PoseRegressor&&) noexcept = default;
PoseRegressor& PoseRegressor::operator=(PoseRegressor&&) noexcept = default;
PoseRegressor::~PoseRegressor() = default;

const ModelInfo& PoseRegressor::info() const { return impl_->info; }

PoseRegressor PoseRegressor::Create(const ModelOptions& options,
                                    const std::vector<Pose>& training_poses,
                                    std::uint64_t seed) {
  options.Check();
  PC_CHECK_INPUT(!training_poses.empty(), "no training poses (empty dataset?)");
  auto impl = std::make_unique<Impl>();
  ModelInfo& info = impl->info;
  info.input_width = options.input_width;
  info.input_height = options.input_height;
  info.head_hidden = options.head_hidden;
  info.sigma_t = ComputeSigmaT(training_poses);
  PC_CHECK_INPUT(info.sigma_t > 0,
                 "the training poses need at least two distinct centres (sigma_t = 0)");
  const Pose mean = MeanPose(training_poses);
  info.translation_mean = mean.translation;

  const internal::ScopedTorchSeed scoped_seed(seed);
  if (options.backbone_script.empty()) {
    info.backbone = BackboneKind::kBuiltin;
    impl->backbone = Backbone::Builtin();
  } else {
    info.backbone = BackboneKind::kTorchScript;
    const std::string source = options.backbone_script.string();
    impl->backbone = Backbone::Script(ReadTextFile(options.backbone_script), source);
  }
  info.feature_dim =
      ProbeFeatureDim(impl->backbone,
                      info,
                      options.backbone_script.empty() ? std::string("built-in backbone")
                                                      : options.backbone_script.string());
  impl->head = PoseHead(info.feature_dim, info.head_hidden);
  torch::Tensor bias = torch::zeros({9});
  const std::array<float, 6> six = SixD(mean.RotationMatrix());
  for (int k = 0; k < 6; ++k) bias[3 + k] = six[static_cast<size_t>(k)];
  impl->head->SetOutputBias(bias);
  return PoseRegressor(std::move(impl));
}

PoseRegressor PoseRegressor::Load(const fs::path& path) {
  const std::string bytes = ReadTextFile(path);
  torch::serialize::InputArchive archive;
  try {
    std::istringstream stream(bytes);
    archive.load_from(stream, torch::kCPU);
  } catch (const c10::Error&) {
    ThrowInputError("{}: not a PoseCompass regressor model (not a torch archive)", path.string());
  }
  c10::IValue metadata;
  PC_CHECK_INPUT(archive.try_read(kMetadataKey, metadata) && metadata.isString(),
                 "{}: a torch file but not a PoseCompass regressor model (no {} metadata; "
                 "a TorchScript backbone goes to --backbone)",
                 path.string(),
                 kMetadataKey);
  auto impl = std::make_unique<Impl>();
  impl->info = ParseMetadata(metadata.toStringRef(), path);
  try {
    if (impl->info.backbone == BackboneKind::kBuiltin) {
      impl->backbone = Backbone::Builtin();
      impl->backbone.LoadBuiltin(archive);
    } else {
      torch::Tensor script;
      archive.read("backbone_script", script, /*is_buffer=*/true);
      const std::vector<std::uint8_t> script_bytes = internal::TensorBytes(script);
      impl->backbone = Backbone::Script(std::string(script_bytes.begin(), script_bytes.end()),
                                        path.string() + " (backbone)");
    }
    impl->head = PoseHead(impl->info.feature_dim, impl->info.head_hidden);
    torch::serialize::InputArchive head;
    archive.read("head", head);
    impl->head->load(head);
  } catch (const c10::Error& e) {
    ThrowInputError(
        "{}: the weights do not fit the network ({})", path.string(), e.what_without_backtrace());
  }
  return PoseRegressor(std::move(impl));
}

void PoseRegressor::Save(const fs::path& path) const {
  torch::serialize::OutputArchive archive;
  archive.write(kMetadataKey, c10::IValue(MetadataJson(impl_->info)));
  impl_->backbone.Save(archive);
  torch::serialize::OutputArchive head;
  impl_->head->save(head);
  archive.write("head", head);
  std::ostringstream stream;
  archive.save_to(stream);
  WriteFileAtomic(path, stream.str());
}

torch::Tensor PoseRegressor::Impl::Features(const ImageCache& images) {
  torch::NoGradGuard no_grad;
  backbone.SetTraining(false);
  const int n = static_cast<int>(images.size());
  std::vector<torch::Tensor> chunks;
  ProgressBar progress("features", n);
  for (int start = 0; start < n; start += kPredictBatch) {
    std::vector<int> indices;
    for (int i = start; i < std::min(n, start + kPredictBatch); ++i) indices.push_back(i);
    chunks.push_back(backbone.Forward(internal::MakeBatch(
        images, indices, ToVector(info.image_mean), ToVector(info.image_std), nullptr)));
    progress.Advance(static_cast<long long>(indices.size()));
  }
  progress.Finish();
  return torch::cat(chunks, 0);
}

TrainSummary PoseRegressor::Impl::Fit(const ImageCache& images,
                                      const std::vector<Pose>& poses,
                                      const TrainOptions& options,
                                      bool head_only) {
  options.Check();
  CheckImages(images, &poses, info);
  torch::set_num_threads(ResolveThreads(options.threads));
  torch::manual_seed(options.seed);
  std::mt19937_64 rng(options.seed);
  const auto [translation_target, rotation_target] = MakeTargets(poses, info);
  const std::vector<double> mean = ToVector(info.image_mean);
  const std::vector<double> std = ToVector(info.image_std);

  std::vector<torch::Tensor> parameters = head->parameters();
  if (head_only) {
    backbone.SetRequiresGrad(false);
    backbone.SetTraining(false);
  } else {
    backbone.SetRequiresGrad(true);
    for (const torch::Tensor& parameter : backbone.Parameters()) parameters.push_back(parameter);
  }
  // Frozen and without jitter, the backbone's output never changes: compute it once.
  const bool cache_features = head_only && !options.augment;
  const Stopwatch stopwatch;
  const torch::Tensor features = cache_features ? Features(images) : torch::Tensor();
  TrainSummary summary;
  summary.feature_seconds = stopwatch.Seconds();

  torch::optim::Adam optimizer(
      parameters,
      torch::optim::AdamOptions(options.learning_rate).weight_decay(options.weight_decay));
  const int n = static_cast<int>(images.size());
  for (int epoch = 0; epoch < options.epochs; ++epoch) {
    const Stopwatch epoch_stopwatch;
    const double learning_rate =
        options.learning_rate * 0.5 * (1.0 + std::cos(std::numbers::pi * epoch / options.epochs));
    for (auto& group : optimizer.param_groups()) {
      static_cast<torch::optim::AdamOptions&>(group.options()).lr(learning_rate);
    }
    head->train(true);
    if (!head_only) backbone.SetTraining(true);
    const std::vector<int> order = internal::SeededPermutation(rng, n);
    EpochSummary epoch_summary;
    epoch_summary.epoch = epoch + 1;
    ProgressBar progress(fmt::format("epoch {}/{}", epoch + 1, options.epochs), n);
    for (int begin = 0; begin < n; begin += options.batch_size) {
      const std::vector<int> indices(order.begin() + begin,
                                     order.begin() + std::min(n, begin + options.batch_size));
      const torch::Tensor index = torch::tensor(indices, torch::kInt64);
      torch::Tensor batch_features;
      if (cache_features) {
        batch_features = features.index_select(0, index);
      } else {
        const internal::JitterFactors jitter =
            options.augment ? internal::DrawJitter(rng, indices.size(), options)
                            : internal::JitterFactors{};
        const torch::Tensor batch =
            internal::MakeBatch(images, indices, mean, std, options.augment ? &jitter : nullptr);
        if (head_only) {
          torch::NoGradGuard no_grad;
          batch_features = backbone.Forward(batch);
        } else {
          batch_features = backbone.Forward(batch);
        }
      }
      const internal::PoseLoss loss =
          internal::ComputePoseLoss(head->forward(batch_features),
                                    translation_target.index_select(0, index),
                                    rotation_target.index_select(0, index));
      optimizer.zero_grad();
      loss.total.backward();
      optimizer.step();
      const double weight = static_cast<double>(indices.size()) / n;
      epoch_summary.loss += weight * loss.total.item<double>();
      epoch_summary.translation_loss += weight * loss.translation.item<double>();
      epoch_summary.rotation_loss += weight * loss.rotation.item<double>();
      progress.Advance(static_cast<long long>(indices.size()));
    }
    progress.Finish();
    epoch_summary.seconds = epoch_stopwatch.Seconds();
    spdlog::info(
        "{} epoch {}/{}: loss {:.4f} (translation {:.4f}, rotation {:.4f}), {:.0f} images/s",
        head_only ? "fine-tune" : "train",
        epoch + 1,
        options.epochs,
        epoch_summary.loss,
        epoch_summary.translation_loss,
        epoch_summary.rotation_loss,
        epoch_summary.seconds > 0 ? n / epoch_summary.seconds : 0.0);
    summary.epochs.push_back(epoch_summary);
    summary.images += n;
  }
  summary.seconds = stopwatch.Seconds();
  backbone.SetRequiresGrad(true);
  head->eval();
  backbone.SetTraining(false);
  return summary;
}

TrainSummary PoseRegressor::Train(const ImageCache& images,
                                  const std::vector<Pose>& poses,
                                  const TrainOptions& options) {
  return impl_->Fit(images, poses, options, /*head_only=*/false);
}

TrainSummary PoseRegressor::FinetuneHead(const ImageCache& images,
                                         const std::vector<Pose>& poses,
                                         const TrainOptions& options) {
  return impl_->Fit(images, poses, options, /*head_only=*/true);
}

std::vector<Pose> PoseRegressor::Predict(const ImageCache& images, int threads) const {
  CheckImages(images, nullptr, impl_->info);
  const internal::ScopedTorchThreads scoped_threads(threads);
  torch::NoGradGuard no_grad;
  impl_->backbone.SetTraining(false);
  impl_->head->eval();
  const ModelInfo& info = impl_->info;
  const int n = static_cast<int>(images.size());
  std::vector<Pose> poses;
  poses.reserve(static_cast<size_t>(n));
  ProgressBar progress("predicting", n);
  for (int start = 0; start < n; start += kPredictBatch) {
    std::vector<int> indices;
    for (int i = start; i < std::min(n, start + kPredictBatch); ++i) indices.push_back(i);
    const torch::Tensor batch = internal::MakeBatch(
        images, indices, ToVector(info.image_mean), ToVector(info.image_std), nullptr);
    const torch::Tensor output =
        impl_->head->forward(impl_->backbone.Forward(batch)).to(torch::kFloat64);
    using torch::indexing::Slice;
    const torch::Tensor rotation = internal::RotationFrom6d(output.index({Slice(), Slice(3, 9)}));
    const auto out = output.accessor<double, 2>();
    const auto rot = rotation.accessor<double, 3>();
    for (size_t k = 0; k < indices.size(); ++k) {
      const int64_t row = static_cast<int64_t>(k);
      Eigen::Matrix3d matrix;
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) matrix(r, c) = rot[row][r][c];
      }
      Pose pose;
      pose.rotation = Eigen::Quaterniond(matrix).normalized();
      pose.translation = info.translation_mean +
                         info.sigma_t * Eigen::Vector3d(out[row][0], out[row][1], out[row][2]);
      poses.push_back(pose);
    }
    progress.Advance(static_cast<long long>(indices.size()));
  }
  progress.Finish();
  return poses;
}

namespace {

std::vector<NamedTensorBytes> StateBytes(
    const std::vector<std::pair<std::string, torch::Tensor>>& state) {
  std::vector<NamedTensorBytes> bytes;
  for (const auto& [name, tensor] : state) bytes.push_back({name, internal::TensorBytes(tensor)});
  return bytes;
}

}  // namespace

std::vector<NamedTensorBytes> PoseRegressor::BackboneState() const {
  return StateBytes(impl_->backbone.NamedState());
}

std::vector<NamedTensorBytes> PoseRegressor::HeadState() const {
  std::vector<std::pair<std::string, torch::Tensor>> state;
  for (const auto& item : impl_->head->named_parameters())
    state.emplace_back(item.key(), item.value());
  for (const auto& item : impl_->head->named_buffers())
    state.emplace_back(item.key(), item.value());
  return StateBytes(state);
}

}  // namespace posecompass
