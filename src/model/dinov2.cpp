#include "omnidist/model/dinov2.hpp"

#include <cmath>

#include "omnidist/core/error.hpp"

namespace omnidist::model {

namespace F = torch::nn::functional;

void ViTAttentionImpl::reset() {
  OD_CHECK(heads_ > 0 && dim_ % heads_ == 0, "ViT attention: embed_dim " , dim_ , " is not a multiple of " , heads_
                                                                             , " heads");
  qkv = register_module("qkv", torch::nn::Linear(dim_, 3 * dim_));
  proj = register_module("proj", torch::nn::Linear(dim_, dim_));
}

torch::Tensor ViTAttentionImpl::forward(const torch::Tensor& x) {
  const int64_t b = x.size(0), n = x.size(1), hd = dim_ / heads_;
  // [B, N, 3·D] → [3, B, heads, N, head_dim]
  auto t = qkv(x).reshape({b, n, 3, heads_, hd}).permute({2, 0, 3, 1, 4});
  auto q = t[0] * std::pow(static_cast<double>(hd), -0.5);
  auto attn = torch::matmul(q, t[1].transpose(-2, -1)).softmax(-1);
  return proj(torch::matmul(attn, t[2]).transpose(1, 2).reshape({b, n, dim_}));
}

void ViTMlpImpl::reset() {
  if (swiglu_) {
    w12 = register_module("w12", torch::nn::Linear(dim_, 2 * hidden_));
    w3 = register_module("w3", torch::nn::Linear(hidden_, dim_));
  } else {
    fc1 = register_module("fc1", torch::nn::Linear(dim_, hidden_));
    fc2 = register_module("fc2", torch::nn::Linear(hidden_, dim_));
  }
}

torch::Tensor ViTMlpImpl::forward(const torch::Tensor& x) {
  if (swiglu_) {
    auto h = w12(x).chunk(2, -1);
    return w3(F::silu(h[0]) * h[1]);
  }
  return fc2(F::gelu(fc1(x)));
}

void PatchEmbedImpl::reset() {
  proj = register_module("proj", torch::nn::Conv2d(torch::nn::Conv2dOptions(3, dim_, patch_).stride(patch_)));
}

torch::Tensor PatchEmbedImpl::forward(const torch::Tensor& x) { return proj(x).flatten(2).transpose(1, 2); }

void ViTBlockImpl::reset() {
  const auto& o = options;
  auto ln = [&] { return torch::nn::LayerNorm(torch::nn::LayerNormOptions({o.embed_dim()}).eps(o.eps())); };
  norm1 = register_module("norm1", ln());
  attn = register_module("attn", ViTAttention(o.embed_dim(), o.num_heads()));
  ls1 = register_module("ls1", LayerScale(o.embed_dim()));
  norm2 = register_module("norm2", ln());
  // DINOv2: the MLP's hidden width is dim·mlp_ratio; SwiGLU takes 2/3 of it,
  // rounded up to a multiple of 8 (vitg: 4096).
  int64_t hidden = static_cast<int64_t>(o.embed_dim() * o.mlp_ratio());
  if (o.swiglu()) hidden = (static_cast<int64_t>(hidden * 2 / 3) + 7) / 8 * 8;
  mlp = register_module("mlp", ViTMlp(o.embed_dim(), hidden, o.swiglu()));
  ls2 = register_module("ls2", LayerScale(o.embed_dim()));
}

torch::Tensor ViTBlockImpl::forward(torch::Tensor x) {
  x = x + ls1(attn(norm1(x)));
  return x + ls2(mlp(norm2(x)));
}

void DinoV2Impl::reset() {
  const auto& o = options;
  OD_CHECK(o.patch_size() > 0 && o.img_size() % o.patch_size() == 0,
           "DINOv2: img_size " , o.img_size() , " is not a multiple of the patch size " , o.patch_size());
  const int64_t grid = o.img_size() / o.patch_size();
  patch_embed = register_module("patch_embed", PatchEmbed(o.patch_size(), o.embed_dim()));
  // DINOv2's initialisation (the values matter only without a checkpoint).
  cls_token = register_parameter("cls_token", torch::randn({1, 1, o.embed_dim()}) * 1e-6);
  pos_embed = register_parameter("pos_embed", torch::randn({1, 1 + grid * grid, o.embed_dim()}) * 0.02);
  mask_token = register_parameter("mask_token", torch::zeros({1, o.embed_dim()}));
  blocks = register_module("blocks", torch::nn::ModuleList());
  for (int64_t i = 0; i < o.depth(); ++i) blocks->push_back(ViTBlock(o));
  norm = register_module("norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({o.embed_dim()}).eps(o.eps())));
}

torch::Tensor DinoV2Impl::position_embedding(int64_t rows, int64_t cols, torch::Dtype dtype) {
  const int64_t n0 = pos_embed.size(1) - 1;
  if (rows * cols == n0 && rows == cols) return pos_embed;
  const double g0 = std::sqrt(static_cast<double>(n0));
  const int64_t side = static_cast<int64_t>(g0);
  const int64_t dim = pos_embed.size(2);
  auto pe = pos_embed.to(torch::kFloat);
  auto patch = pe.slice(1, 1).reshape({1, side, side, dim}).permute({0, 3, 1, 2});
  // The scale factors themselves go to the resampler (not an output size):
  // with the offset, an axis that keeps 37 patches is still resampled by
  // 37.1/37, as the reference does.
  const std::vector<double> scale = {(rows + options.interpolate_offset()) / g0,
                                     (cols + options.interpolate_offset()) / g0};
  patch = F::interpolate(patch, F::InterpolateFuncOptions()
                                    .scale_factor(scale)
                                    .mode(torch::kBicubic)
                                    .align_corners(false)
                                    .recompute_scale_factor(false));
  OD_CHECK(patch.size(2) == rows && patch.size(3) == cols,
           "DINOv2: position embedding resampled to " , patch.size(2) , "x" , patch.size(3) , ", expected " , rows
                                                      , "x" , cols);
  patch = patch.permute({0, 2, 3, 1}).reshape({1, rows * cols, dim});
  return torch::cat({pe.slice(1, 0, 1), patch}, 1).to(dtype);
}

std::vector<torch::Tensor> DinoV2Impl::intermediate_layers(const torch::Tensor& x, const std::vector<int64_t>& taps) {
  const int64_t p = options.patch_size();
  OD_CHECK(x.dim() == 4 && x.size(1) == 3, "DINOv2: expected [B, 3, H, W], got " , x.sizes());
  OD_CHECK(x.size(2) % p == 0 && x.size(3) % p == 0,
           "DINOv2: input " , x.size(2) , "x" , x.size(3) , " is not a multiple of the patch size " , p);
  for (size_t i = 0; i < taps.size(); ++i)
    OD_CHECK(taps[i] >= 0 && taps[i] < options.depth() && (i == 0 || taps[i] > taps[i - 1]),
             "DINOv2: block taps must be ascending in [0, " , options.depth() , ")");
  auto t = patch_embed(x);
  t = torch::cat({cls_token.expand({t.size(0), -1, -1}).to(t.dtype()), t}, 1);
  t = t + position_embedding(x.size(2) / p, x.size(3) / p, t.scalar_type());
  std::vector<torch::Tensor> out;
  size_t next = 0;
  for (int64_t i = 0; i < options.depth() && next < taps.size(); ++i) {
    t = blocks[i]->as<ViTBlock>()->forward(t);
    if (i == taps[next]) {
      out.push_back(norm(t).slice(1, 1));
      ++next;
    }
  }
  return out;
}

}  // namespace omnidist::model
