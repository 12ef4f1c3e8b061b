#pragma once
// The DPT head of Depth-Anything-V2: four ViT token maps reassembled to four
// scales (1×1 projections, ×4 and ×2 transposed convs, identity, a stride-2
// conv), fused coarse to fine by RefineNet blocks (residual conv units,
// bilinear upsampling with align_corners), then convolutions to one channel
// at the input resolution. Module names mirror the official state dict
// (`projects.N`, `resize_layers.N`, `scratch.layerN_rn`,
// `scratch.refinenetN.{resConfUnit1,resConfUnit2,out_conv}`,
// `scratch.output_conv1`, `scratch.output_conv2.{0,2}`).
#include <torch/torch.h>

#include <vector>

namespace omnidist::model {

struct DptHeadOptions {
  TORCH_ARG(int64_t, in_channels) = 384;   ///< the ViT's embed_dim
  TORCH_ARG(int64_t, features) = 64;       ///< channels of the fusion path
  TORCH_ARG(std::vector<int64_t>, out_channels) = std::vector<int64_t>{48, 96, 192, 384};  ///< per tap, after the projection
  TORCH_ARG(bool, metric) = false;         ///< last activation: sigmoid (metric depth) instead of ReLU (relative)
};

/// relu → conv1 → relu → conv2, plus the input.
class ResidualConvUnitImpl : public torch::nn::Cloneable<ResidualConvUnitImpl> {
 public:
  explicit ResidualConvUnitImpl(int64_t features) : features_(features) { reset(); }
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr};

 private:
  int64_t features_;
};
TORCH_MODULE(ResidualConvUnit);

/// x (+ resConfUnit1(skip)) → resConfUnit2 → bilinear (align_corners) to
/// `size`, or ×2 without one → 1×1 out_conv.
class FeatureFusionBlockImpl : public torch::nn::Cloneable<FeatureFusionBlockImpl> {
 public:
  explicit FeatureFusionBlockImpl(int64_t features) : features_(features) { reset(); }
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& skip = {}, std::vector<int64_t> size = {});
  ResidualConvUnit resConfUnit1{nullptr}, resConfUnit2{nullptr};
  torch::nn::Conv2d out_conv{nullptr};

 private:
  int64_t features_;
};
TORCH_MODULE(FeatureFusionBlock);

/// The official `scratch` module: layerN_rn (3×3 to `features`), refinenetN,
/// output_conv1 and output_conv2.
class DptScratchImpl : public torch::nn::Cloneable<DptScratchImpl> {
 public:
  explicit DptScratchImpl(DptHeadOptions o) : options(std::move(o)) { reset(); }
  void reset() override;
  DptHeadOptions options;
  torch::nn::Conv2d layer_rn[4] = {nullptr, nullptr, nullptr, nullptr};
  FeatureFusionBlock refinenet[4] = {nullptr, nullptr, nullptr, nullptr};
  torch::nn::Conv2d output_conv1{nullptr};
  torch::nn::Sequential output_conv2{nullptr};
};
TORCH_MODULE(DptScratch);

class DptHeadImpl : public torch::nn::Cloneable<DptHeadImpl> {
 public:
  explicit DptHeadImpl(DptHeadOptions o = {}) : options(std::move(o)) { reset(); }
  void reset() override;
  /// `tokens`: four [B, rows·cols, in_channels] maps (normed patch tokens)
  /// → [B, 1, rows·patch, cols·patch].
  torch::Tensor forward(const std::vector<torch::Tensor>& tokens, int64_t rows, int64_t cols, int64_t patch = 14);
  DptHeadOptions options;
  torch::nn::ModuleList projects, resize_layers;
  DptScratch scratch{nullptr};
};
TORCH_MODULE(DptHead);

}  // namespace omnidist::model
