#include "omnidist/model/dpt_head.hpp"

#include <string>

#include "omnidist/core/error.hpp"

namespace omnidist::model {

namespace F = torch::nn::functional;
using torch::nn::Conv2d;
using torch::nn::Conv2dOptions;

namespace {

Conv2d conv3x3(int64_t in, int64_t out, bool bias = true) {
  return Conv2d(Conv2dOptions(in, out, 3).padding(1).bias(bias));
}

torch::Tensor bilinear(const torch::Tensor& x, std::vector<int64_t> size) {
  return F::interpolate(x, F::InterpolateFuncOptions().size(std::move(size)).mode(torch::kBilinear).align_corners(true));
}

}  // namespace

void ResidualConvUnitImpl::reset() {
  conv1 = register_module("conv1", conv3x3(features_, features_));
  conv2 = register_module("conv2", conv3x3(features_, features_));
}

torch::Tensor ResidualConvUnitImpl::forward(const torch::Tensor& x) {
  return conv2(torch::relu(conv1(torch::relu(x)))) + x;
}

void FeatureFusionBlockImpl::reset() {
  resConfUnit1 = register_module("resConfUnit1", ResidualConvUnit(features_));
  resConfUnit2 = register_module("resConfUnit2", ResidualConvUnit(features_));
  out_conv = register_module("out_conv", Conv2d(Conv2dOptions(features_, features_, 1)));
}

torch::Tensor FeatureFusionBlockImpl::forward(const torch::Tensor& x, const torch::Tensor& skip,
                                              std::vector<int64_t> size) {
  auto y = skip.defined() ? x + resConfUnit1(skip) : x;
  y = resConfUnit2(y);
  // Without a size: ×2 (align_corners maps the corners, so only the size matters).
  if (size.empty()) size = {2 * y.size(2), 2 * y.size(3)};
  return out_conv(bilinear(y, std::move(size)));
}

void DptHeadImpl::reset() {
  const auto& o = options;
  const auto& oc = o.out_channels();
  OD_CHECK(oc.size() == 4, "DPT head: out_channels needs 4 values, got ", oc.size());
  projects = register_module("projects", torch::nn::ModuleList());
  for (int64_t c : oc) projects->push_back(Conv2d(Conv2dOptions(o.in_channels(), c, 1)));
  resize_layers = register_module("resize_layers", torch::nn::ModuleList());
  using torch::nn::ConvTranspose2d, torch::nn::ConvTranspose2dOptions;
  resize_layers->push_back(ConvTranspose2d(ConvTranspose2dOptions(oc[0], oc[0], 4).stride(4)));
  resize_layers->push_back(ConvTranspose2d(ConvTranspose2dOptions(oc[1], oc[1], 2).stride(2)));
  resize_layers->push_back(torch::nn::Identity());
  resize_layers->push_back(Conv2d(Conv2dOptions(oc[3], oc[3], 3).stride(2).padding(1)));

  scratch = register_module("scratch", DptScratch(o));
}

void DptScratchImpl::reset() {
  const auto& oc = options.out_channels();
  const int64_t f = options.features();
  for (int i = 0; i < 4; ++i) {
    const std::string n = std::to_string(i + 1);
    layer_rn[i] = register_module("layer" + n + "_rn", conv3x3(oc[i], f, /*bias=*/false));
    refinenet[i] = register_module("refinenet" + n, FeatureFusionBlock(f));
  }
  output_conv1 = register_module("output_conv1", conv3x3(f, f / 2));
  // Indices as the official Sequential: 0 conv, 1 ReLU, 2 conv, 3 ReLU (relative) or Sigmoid (metric).
  output_conv2 = torch::nn::Sequential(conv3x3(f / 2, 32), torch::nn::ReLU(), Conv2d(Conv2dOptions(32, 1, 1)));
  if (options.metric())
    output_conv2->push_back(torch::nn::Sigmoid());
  else
    output_conv2->push_back(torch::nn::ReLU());
  register_module("output_conv2", output_conv2);
}

namespace {
// LibTorch 1.13 sends a CPU bf16 transposed convolution to oneDNN's forward
// convolution on AVX512 CPUs: a wrong shape and wrong values (a 4×4 stride-4
// layer turns 8×8 into 2×2; on smaller maps it throws). The two upsampling
// layers (well under 1 % of the FLOPs) compute in fp32 there and return the
// input's dtype.
torch::Tensor upsample(torch::nn::ConvTranspose2dImpl& layer, const torch::Tensor& x) {
  if (x.scalar_type() == torch::kFloat || !x.is_cpu()) return layer.forward(x);
  // The layers built above: kernel = stride, no padding, one group.
  auto w = layer.weight.to(torch::kFloat);
  auto b = layer.bias.defined() ? layer.bias.to(torch::kFloat) : torch::Tensor();
  return torch::conv_transpose2d(x.to(torch::kFloat), w, b, layer.options.stride()).to(x.scalar_type());
}
}  // namespace

torch::Tensor DptHeadImpl::forward(const std::vector<torch::Tensor>& tokens, int64_t rows, int64_t cols,
                                   int64_t patch) {
  OD_CHECK(tokens.size() == 4, "DPT head: expected 4 token maps, got ", tokens.size());
  torch::Tensor layer[4];
  for (int i = 0; i < 4; ++i) {
    const auto& t = tokens[i];  // [B, rows·cols, C] → [B, C, rows, cols]
    auto x = t.permute({0, 2, 1}).reshape({t.size(0), t.size(2), rows, cols});
    x = projects[i]->as<Conv2d>()->forward(x);
    if (i < 2) x = upsample(*resize_layers[i]->as<torch::nn::ConvTranspose2d>(), x);
    if (i == 3) x = resize_layers[3]->as<Conv2d>()->forward(x);
    layer[i] = scratch->layer_rn[i](x);
  }
  auto size_of = [](const torch::Tensor& t) { return std::vector<int64_t>{t.size(2), t.size(3)}; };
  auto& s = *scratch;
  auto path = s.refinenet[3](layer[3], torch::Tensor(), size_of(layer[2]));
  path = s.refinenet[2](path, layer[2], size_of(layer[1]));
  path = s.refinenet[1](path, layer[1], size_of(layer[0]));
  path = s.refinenet[0](path, layer[0]);
  auto out = s.output_conv1(path);
  out = bilinear(out, {rows * patch, cols * patch});
  return s.output_conv2->forward(out);
}

}  // namespace omnidist::model
