#pragma once
// The DINOv2 vision transformer as Depth-Anything-V2 uses it: 14-pixel
// patches, a class token, a learned position embedding made for a 518² input
// (37² patches) and resampled to any other grid, pre-norm blocks with
// LayerScale, and the patch tokens of chosen blocks, each through the final
// LayerNorm. Module names mirror the official state dict (`cls_token`,
// `pos_embed`, `patch_embed.proj`, `blocks.N.{norm1,attn.qkv,attn.proj,ls1,
// norm2,mlp.fc1,mlp.fc2,ls2}`, `norm`), so a checkpoint's `pretrained.*`
// tensors load by their own names.
//
//   DinoV2 vit(DinoV2Options().embed_dim(384).depth(12).num_heads(6));
//   auto taps = vit->intermediate_layers(x, {2, 5, 8, 11});  // 4 × [B, N, 384]
#include <torch/torch.h>

#include <vector>

namespace omnidist::model {

struct DinoV2Options {
  TORCH_ARG(int64_t, embed_dim) = 384;
  TORCH_ARG(int64_t, depth) = 12;
  TORCH_ARG(int64_t, num_heads) = 6;
  TORCH_ARG(double, mlp_ratio) = 4.0;
  TORCH_ARG(bool, swiglu) = false;        ///< vitg's feed-forward (w12, w3; SiLU gate) instead of fc1/GELU/fc2
  TORCH_ARG(int64_t, patch_size) = 14;
  TORCH_ARG(int64_t, img_size) = 518;     ///< the position embedding's grid is img_size / patch_size squared
  TORCH_ARG(double, interpolate_offset) = 0.1;  ///< added to the target grid before the bicubic scale factor
  TORCH_ARG(double, eps) = 1e-6;          ///< LayerNorm epsilon
};

/// The `LayerScale` of a block: x · gamma (per channel).
class LayerScaleImpl : public torch::nn::Cloneable<LayerScaleImpl> {
 public:
  explicit LayerScaleImpl(int64_t dim) : dim_(dim) { reset(); }
  void reset() override { gamma = register_parameter("gamma", torch::ones({dim_})); }
  torch::Tensor forward(const torch::Tensor& x) { return x * gamma; }
  torch::Tensor gamma;

 private:
  int64_t dim_;
};
TORCH_MODULE(LayerScale);

/// Multi-head self-attention: one qkv projection laid out [q | k | v], each
/// head-major; q scaled by head_dim^-0.5 before q·kᵀ; softmax over the keys.
class ViTAttentionImpl : public torch::nn::Cloneable<ViTAttentionImpl> {
 public:
  ViTAttentionImpl(int64_t dim, int64_t heads) : dim_(dim), heads_(heads) { reset(); }
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Linear qkv{nullptr}, proj{nullptr};

 private:
  int64_t dim_, heads_;
};
TORCH_MODULE(ViTAttention);

/// The feed-forward: fc1 → GELU (exact, erf) → fc2, or with `swiglu`
/// w12 → SiLU(first half) · second half → w3.
class ViTMlpImpl : public torch::nn::Cloneable<ViTMlpImpl> {
 public:
  ViTMlpImpl(int64_t dim, int64_t hidden, bool swiglu) : dim_(dim), hidden_(hidden), swiglu_(swiglu) { reset(); }
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};  ///< the MLP
  torch::nn::Linear w12{nullptr}, w3{nullptr};   ///< the SwiGLU feed-forward

 private:
  int64_t dim_, hidden_;
  bool swiglu_;
};
TORCH_MODULE(ViTMlp);

/// The patch embedding: a conv with kernel = stride = patch size, flattened
/// to tokens [B, rows·cols, D].
class PatchEmbedImpl : public torch::nn::Cloneable<PatchEmbedImpl> {
 public:
  PatchEmbedImpl(int64_t patch, int64_t dim) : patch_(patch), dim_(dim) { reset(); }
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Conv2d proj{nullptr};

 private:
  int64_t patch_, dim_;
};
TORCH_MODULE(PatchEmbed);

/// x + ls1(attn(norm1(x))), then + ls2(mlp(norm2(x))).
class ViTBlockImpl : public torch::nn::Cloneable<ViTBlockImpl> {
 public:
  explicit ViTBlockImpl(DinoV2Options o) : options(std::move(o)) { reset(); }
  void reset() override;
  torch::Tensor forward(torch::Tensor x);
  DinoV2Options options;
  torch::nn::LayerNorm norm1{nullptr}, norm2{nullptr};
  ViTAttention attn{nullptr};
  LayerScale ls1{nullptr}, ls2{nullptr};
  ViTMlp mlp{nullptr};
};
TORCH_MODULE(ViTBlock);

class DinoV2Impl : public torch::nn::Cloneable<DinoV2Impl> {
 public:
  explicit DinoV2Impl(DinoV2Options o = {}) : options(std::move(o)) { reset(); }
  void reset() override;
  /// Patch tokens of blocks `taps` (0-based, ascending), each through the
  /// final norm: [B, (H/14)·(W/14), D], row-major over the patch grid. H and W
  /// must be multiples of the patch size.
  std::vector<torch::Tensor> intermediate_layers(const torch::Tensor& x, const std::vector<int64_t>& taps);
  /// The position embedding for a grid of rows × cols patches, [1, 1 + rows·cols, D]:
  /// the stored one when the grid is the one it was made for and square,
  /// else its patch part resampled bicubically (fp32) by the scale factors
  /// (g + interpolate_offset) / grid0, as DINOv2 does.
  torch::Tensor position_embedding(int64_t rows, int64_t cols, torch::Dtype dtype);
  DinoV2Options options;
  torch::Tensor cls_token, pos_embed, mask_token;  ///< mask_token: in the state dict, unused at inference
  PatchEmbed patch_embed{nullptr};
  torch::nn::ModuleList blocks;
  torch::nn::LayerNorm norm{nullptr};
};
TORCH_MODULE(DinoV2);

}  // namespace omnidist::model
