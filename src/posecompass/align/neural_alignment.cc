#include "posecompass/align/neural_alignment.h"

#include <spdlog/spdlog.h>
#include <torch/nn/module.h>
#include <torch/nn/modules/conv.h>
#include <torch/optim/adam.h>
#include <torch/script.h>
#include <torch/utils.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "posecompass/align/colour_transfer.h"
#include "posecompass/regressor/common/regressor_options.h"
#include "posecompass/util/error.h"
#include "posecompass/util/stopwatch.h"

namespace posecompass {

namespace nn = torch::nn;

namespace {

// [H, W, 3] floats -> [1, 3, H, W].
torch::Tensor ToTensor(const Image& image) {
  return torch::from_blob(
             const_cast<float*>(image.data.data()), {image.height, image.width, 3}, torch::kFloat32)
      .permute({2, 0, 1})
      .unsqueeze(0)
      .contiguous();
}

// [1, 3, H, W] -> [H, W, 3] floats clamped to [0, 1].
Image FromTensor(const torch::Tensor& tensor) {
  const torch::Tensor hwc = tensor.squeeze(0).permute({1, 2, 0}).clamp(0.0, 1.0).contiguous();
  Image image(static_cast<int>(hwc.size(1)), static_cast<int>(hwc.size(0)), 3);
  std::copy_n(hwc.data_ptr<float>(), image.data.size(), image.data.begin());
  return image;
}

// out = x + conv(relu(conv(relu(conv(x))))), the last conv starting at zero.
class ResidualNetImpl : public nn::Module {
 public:
  explicit ResidualNetImpl(int channels)
      : first_(register_module("first", nn::Conv2d(nn::Conv2dOptions(3, channels, 3).padding(1)))),
        middle_(register_module("middle",
                                nn::Conv2d(nn::Conv2dOptions(channels, channels, 3).padding(1)))),
        last_(register_module("last", nn::Conv2d(nn::Conv2dOptions(channels, 3, 3).padding(1)))) {
    torch::NoGradGuard no_grad;
    last_->weight.zero_();
    last_->bias.zero_();
  }
  torch::Tensor forward(const torch::Tensor& x) {
    return x + last_->forward(torch::relu(middle_->forward(torch::relu(first_->forward(x)))));
  }

 private:
  nn::Conv2d first_, middle_, last_;
};
TORCH_MODULE(ResidualNet);

bool IsHeldOut(int i, int n, const LearnedAlignmentOptions& options) {
  const int block = std::max(1, std::min(options.holdout_block, n / options.holdout_every));
  return (i / block) % options.holdout_every == options.holdout_every - 1;
}

}  // namespace

void LearnedAlignmentOptions::Check() const {
  PC_CHECK_INPUT(channels >= 1 && channels <= 256,
                 "learned alignment channels {} must be in [1, 256]",
                 channels);
  PC_CHECK_INPUT(steps >= 1, "learned alignment steps {} must be at least 1", steps);
  PC_CHECK_INPUT(batch_size >= 1, "learned alignment batch size {} must be at least 1", batch_size);
  PC_CHECK_INPUT(crop >= 8, "learned alignment crop {} must be at least 8 pixels", crop);
  PC_CHECK_INPUT(std::isfinite(learning_rate) && learning_rate > 0,
                 "learned alignment learning rate {} must be positive",
                 learning_rate);
  PC_CHECK_INPUT(holdout_every >= 2 && holdout_block >= 1,
                 "hold-out: every {} blocks of {} pairs (need every >= 2, block >= 1)",
                 holdout_every,
                 holdout_block);
  PC_CHECK_INPUT(threads >= 0, "threads {} must be non-negative", threads);
}

AlignmentQuality MeasureAlignment(const std::vector<Image>& predicted,
                                  const std::vector<Image>& real) {
  PC_CHECK_INPUT(predicted.size() == real.size(),
                 "{} images against {} real ones",
                 predicted.size(),
                 real.size());
  AlignmentQuality quality;
  if (predicted.empty()) return quality;
  for (size_t i = 0; i < predicted.size(); ++i) {
    PC_CHECK_INPUT(predicted[i].data.size() == real[i].data.size(), "pair {}: sizes differ", i);
    double absolute = 0.0, squared = 0.0;
    for (size_t k = 0; k < real[i].data.size(); ++k) {
      const double d = static_cast<double>(predicted[i].data[k]) - real[i].data[k];
      absolute += std::abs(d);
      squared += d * d;
    }
    const double n = static_cast<double>(real[i].data.size());
    quality.l1 += absolute / n;
    const double mse = squared / n;
    quality.psnr_db += mse > 1e-10 ? -10.0 * std::log10(mse) : 100.0;
  }
  quality.l1 /= static_cast<double>(predicted.size());
  quality.psnr_db /= static_cast<double>(predicted.size());
  return quality;
}

struct LearnedAlignment::Impl {
  ResidualNet net{nullptr};
};

LearnedAlignment::LearnedAlignment(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
LearnedAlignment::LearnedAlignment(LearnedAlignment&&) noexcept = default;
LearnedAlignment& LearnedAlignment::operator=(LearnedAlignment&&) noexcept = default;
LearnedAlignment::~LearnedAlignment() = default;

LearnedAlignment LearnedAlignment::Train(const std::vector<Image>& renders,
                                         const std::vector<Image>& reals,
                                         const LearnedAlignmentOptions& options,
                                         LearnedAlignmentSummary* summary) {
  options.Check();
  PC_CHECK_INPUT(renders.size() == reals.size(),
                 "{} renders but {} real images",
                 renders.size(),
                 reals.size());
  const int n = static_cast<int>(renders.size());
  PC_CHECK_INPUT(n >= 2, "learned alignment needs at least 2 (render, real) pairs, got {}", n);
  std::vector<int> train, heldout;
  int crop = options.crop;
  for (int i = 0; i < n; ++i) {
    const Image& render = renders[static_cast<size_t>(i)];
    CheckRgbImage(render, "a render");
    CheckRgbImage(reals[static_cast<size_t>(i)], "a real image");
    PC_CHECK_INPUT(render.width == reals[static_cast<size_t>(i)].width &&
                       render.height == reals[static_cast<size_t>(i)].height,
                   "pair {}: render {}x{} but real image {}x{}",
                   i,
                   render.width,
                   render.height,
                   reals[static_cast<size_t>(i)].width,
                   reals[static_cast<size_t>(i)].height);
    crop = std::min({crop, render.width, render.height});
    (IsHeldOut(i, n, options) ? heldout : train).push_back(i);
  }
  const Stopwatch stopwatch;
  torch::set_num_threads(ResolveThreads(options.threads));
  torch::manual_seed(options.seed);
  std::mt19937_64 rng(options.seed);
  auto impl = std::make_unique<Impl>();
  impl->net = ResidualNet(options.channels);
  std::vector<torch::Tensor> inputs, targets;  // [1, 3, H, W] each
  for (const int i : train) {
    inputs.push_back(ToTensor(renders[static_cast<size_t>(i)]));
    targets.push_back(ToTensor(reals[static_cast<size_t>(i)]));
  }
  torch::optim::Adam optimizer(impl->net->parameters(),
                               torch::optim::AdamOptions(options.learning_rate));
  using torch::indexing::Slice;
  double running = 0.0;
  for (int step = 0; step < options.steps; ++step) {
    const double rate =
        options.learning_rate * 0.5 * (1.0 + std::cos(std::numbers::pi * step / options.steps));
    static_cast<torch::optim::AdamOptions&>(optimizer.param_groups()[0].options()).lr(rate);
    std::vector<torch::Tensor> x, y;
    for (int b = 0; b < options.batch_size; ++b) {
      const size_t k = static_cast<size_t>(rng() % inputs.size());
      const int64_t height = inputs[k].size(2), width = inputs[k].size(3);
      const int64_t top =
          static_cast<int64_t>(rng() % static_cast<std::uint64_t>(height - crop + 1));
      const int64_t left =
          static_cast<int64_t>(rng() % static_cast<std::uint64_t>(width - crop + 1));
      const auto window = std::vector<at::indexing::TensorIndex>{
          Slice(), Slice(), Slice(top, top + crop), Slice(left, left + crop)};
      x.push_back(inputs[k].index(window));
      y.push_back(targets[k].index(window));
    }
    const torch::Tensor loss = torch::l1_loss(impl->net->forward(torch::cat(x)), torch::cat(y));
    optimizer.zero_grad();
    loss.backward();
    optimizer.step();
    running += loss.item<double>();
    if ((step + 1) % 100 == 0 || step + 1 == options.steps) {
      spdlog::info("learned alignment step {}/{}: L1 {:.4f}",
                   step + 1,
                   options.steps,
                   running / ((step % 100) + 1));
      running = 0.0;
    }
  }
  impl->net->eval();
  LearnedAlignment alignment(std::move(impl));
  if (summary != nullptr) {
    std::vector<Image> raw, aligned, real;
    for (const int i : heldout) {
      raw.push_back(renders[static_cast<size_t>(i)]);
      aligned.push_back(alignment.Apply(renders[static_cast<size_t>(i)]));
      real.push_back(reals[static_cast<size_t>(i)]);
    }
    summary->train_pairs = static_cast<int>(train.size());
    summary->heldout_pairs = static_cast<int>(heldout.size());
    summary->heldout_before = MeasureAlignment(raw, real);
    summary->heldout_after = MeasureAlignment(aligned, real);
    summary->seconds = stopwatch.Seconds();
  }
  return alignment;
}

Image LearnedAlignment::Apply(const Image& render) const {
  CheckRgbImage(render, "the render");
  torch::NoGradGuard no_grad;
  return FromTensor(impl_->net->forward(ToTensor(render)));
}

struct ScriptAlignment::Impl {
  mutable torch::jit::Module module;
  std::string source;
};

ScriptAlignment::ScriptAlignment(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ScriptAlignment::ScriptAlignment(ScriptAlignment&&) noexcept = default;
ScriptAlignment& ScriptAlignment::operator=(ScriptAlignment&&) noexcept = default;
ScriptAlignment::~ScriptAlignment() = default;

ScriptAlignment ScriptAlignment::Load(const std::filesystem::path& path) {
  std::error_code ec;
  PC_CHECK_INPUT(std::filesystem::is_regular_file(path, ec), "{}: no such file", path.string());
  auto impl = std::make_unique<Impl>();
  impl->source = path.string();
  try {
    impl->module = torch::jit::load(path.string(), torch::kCPU);
  } catch (const c10::Error& e) {
    ThrowInputError("{}: not a TorchScript module ({})", path.string(), e.what_without_backtrace());
  }
  impl->module.eval();
  return ScriptAlignment(std::move(impl));
}

Image ScriptAlignment::Apply(const Image& render, const Image& real) const {
  CheckRgbImage(render, "the render");
  CheckRgbImage(real, "the real image");
  PC_CHECK_INPUT(render.width == real.width && render.height == real.height,
                 "render {}x{} and real image {}x{} differ in size",
                 render.width,
                 render.height,
                 real.width,
                 real.height);
  torch::NoGradGuard no_grad;
  c10::IValue output;
  try {
    output = impl_->module.forward({ToTensor(render), ToTensor(real)});
  } catch (const c10::Error& e) {
    ThrowInputError("{}: the alignment module fails on a [1, 3, {}, {}] pair ({})",
                    impl_->source,
                    render.height,
                    render.width,
                    e.what_without_backtrace());
  }
  PC_CHECK_INPUT(output.isTensor(), "{}: the alignment module must return a tensor", impl_->source);
  const torch::Tensor aligned = output.toTensor().to(torch::kFloat32);
  PC_CHECK_INPUT(
      aligned.dim() == 4 && aligned.size(0) == 1 && aligned.size(1) == 3 &&
          aligned.size(2) == render.height && aligned.size(3) == render.width,
      "{}: the alignment module returned {} for a [1, 3, {}, {}] render; expected the same shape",
      impl_->source,
      fmt::format("[{}]", fmt::join(aligned.sizes().vec(), ", ")),
      render.height,
      render.width);
  return FromTensor(aligned);
}

}  // namespace posecompass
