#include "posecompass/regressor/image/network.h"

#include <algorithm>
#include <cstring>
#include <sstream>

#include "posecompass/util/error.h"

namespace posecompass::internal {

namespace nn = torch::nn;

namespace {

void AddConvLayer(nn::Sequential& layers, int in, int out, int stride, int kernel = 3) {
  layers->push_back(nn::Conv2d(
      nn::Conv2dOptions(in, out, kernel).stride(stride).padding(kernel / 2).bias(false)));
  layers->push_back(nn::BatchNorm2d(out));
  layers->push_back(nn::ReLU(nn::ReLUOptions(true)));
}

}  // namespace

BuiltinBackboneImpl::BuiltinBackboneImpl() {
  AddConvLayer(layers_, 3, 16, 2);
  AddConvLayer(layers_, 16, 32, 2);
  AddConvLayer(layers_, 32, 32, 1);
  AddConvLayer(layers_, 32, 64, 2);
  AddConvLayer(layers_, 64, 64, 1);
  AddConvLayer(layers_, 64, 128, 2);
  AddConvLayer(layers_, 128, 128, 1);
  AddConvLayer(layers_, 128, 32, 1, /*kernel=*/1);
  layers_->push_back(nn::AdaptiveAvgPool2d(nn::AdaptiveAvgPool2dOptions({3, 4})));
  layers_->push_back(nn::Flatten());
  register_module("layers", layers_);
}

torch::Tensor BuiltinBackboneImpl::forward(const torch::Tensor& images) {
  return layers_->forward(images);
}

PoseHeadImpl::PoseHeadImpl(int feature_dim, int hidden)
    : hidden_(register_module("hidden", nn::Linear(feature_dim, hidden))),
      output_(register_module("output", nn::Linear(hidden, 9))) {}

torch::Tensor PoseHeadImpl::forward(const torch::Tensor& features) {
  return output_->forward(torch::relu(hidden_->forward(features)));
}

void PoseHeadImpl::SetOutputBias(const torch::Tensor& bias) {
  torch::NoGradGuard no_grad;
  output_->bias.copy_(bias);
}

Backbone Backbone::Builtin() {
  Backbone backbone;
  backbone.builtin_ = BuiltinBackbone();
  return backbone;
}

Backbone Backbone::Script(const std::string& bytes, const std::string& source) {
  Backbone backbone;
  std::istringstream stream(bytes);
  try {
    backbone.script_ = torch::jit::load(stream, torch::kCPU);
  } catch (const c10::Error& e) {
    ThrowInputError("{}: not a TorchScript module ({})", source, e.what_without_backtrace());
  }
  return backbone;
}

torch::Tensor Backbone::Forward(const torch::Tensor& images) {
  if (builtin_) return builtin_->forward(images);
  const c10::IValue output = script_.forward({images});
  PC_CHECK_INPUT(output.isTensor(), "the TorchScript backbone must return a tensor [B, D]");
  return output.toTensor();
}

std::vector<torch::Tensor> Backbone::Parameters() {
  if (builtin_) return builtin_->parameters();
  std::vector<torch::Tensor> parameters;
  for (const torch::Tensor& parameter : script_.parameters()) parameters.push_back(parameter);
  return parameters;
}

std::vector<std::pair<std::string, torch::Tensor>> Backbone::NamedState() {
  std::vector<std::pair<std::string, torch::Tensor>> state;
  if (builtin_) {
    for (const auto& item : builtin_->named_parameters())
      state.emplace_back(item.key(), item.value());
    for (const auto& item : builtin_->named_buffers()) state.emplace_back(item.key(), item.value());
  } else {
    for (const auto& item : script_.named_parameters()) state.emplace_back(item.name, item.value);
    for (const auto& item : script_.named_buffers()) state.emplace_back(item.name, item.value);
  }
  return state;
}

void Backbone::SetTraining(bool training) {
  if (builtin_) {
    builtin_->train(training);
  } else {
    script_.train(training);
  }
}

void Backbone::SetRequiresGrad(bool requires_grad) {
  for (torch::Tensor& parameter : Parameters()) parameter.requires_grad_(requires_grad);
}

void Backbone::Save(torch::serialize::OutputArchive& archive) {
  if (builtin_) {
    torch::serialize::OutputArchive nested;
    builtin_->save(nested);
    archive.write("backbone", nested);
    return;
  }
  std::ostringstream stream;
  script_.save(stream);
  const std::string bytes = stream.str();
  torch::Tensor tensor = torch::empty({static_cast<int64_t>(bytes.size())}, torch::kUInt8);
  std::memcpy(tensor.data_ptr(), bytes.data(), bytes.size());
  archive.write("backbone_script", tensor, /*is_buffer=*/true);
}

void Backbone::LoadBuiltin(torch::serialize::InputArchive& archive) {
  torch::serialize::InputArchive nested;
  archive.read("backbone", nested);
  builtin_->load(nested);
}

}  // namespace posecompass::internal
