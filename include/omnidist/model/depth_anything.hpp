#pragma once
// Depth-Anything-V2 (the paper's Y7-DA2 baseline) as a LibTorch module: the
// DINOv2 encoder (`pretrained`, model/dinov2.hpp) and the DPT head
// (`depth_head`, model/dpt_head.hpp), built for the official sizes, with the
// relative (disparity: ReLU output, larger = nearer) or the metric-depth head
// (sigmoid · max_depth, metres) of the official `metric_depth/` code. The
// official .pth state dicts load by their own names.
//
//   DepthAnything da(DepthAnythingOptions::preset("vits"));
//   load_depth_anything_weights(*da, "depth_anything_v2_vits.pth");
//   auto d = da->forward(x);   // x [B, 3, H, W], H, W multiples of 14 → [B, H, W]
#include <torch/torch.h>

#include <string>
#include <vector>

#include "omnidist/model/dinov2.hpp"
#include "omnidist/model/dpt_head.hpp"

namespace omnidist::model {

struct DepthAnythingOptions {
  TORCH_ARG(std::string, arch) = "vits";  ///< the preset it came from (vits | vitb | vitl | vitg), or "custom"
  TORCH_ARG(DinoV2Options, encoder);
  TORCH_ARG(DptHeadOptions, head);
  TORCH_ARG(std::vector<int64_t>, taps) = std::vector<int64_t>{2, 5, 8, 11};  ///< encoder blocks the head reads
  TORCH_ARG(bool, metric) = false;        ///< metric depth (sigmoid · max_depth) instead of relative disparity
  TORCH_ARG(double, max_depth) = 20.0;    ///< metres, metric model only (official: 20 indoor, 80 outdoor)

 public:
  /// The official configurations: vits (24.8 M parameters), vitb (97.5 M),
  /// vitl (335.3 M), vitg (1.3 B; SwiGLU feed-forward). Unknown → ConfigError
  /// naming `key`.
  static DepthAnythingOptions preset(const std::string& arch, const std::string& key = "arch");
};

class DepthAnythingImpl : public torch::nn::Cloneable<DepthAnythingImpl> {
 public:
  explicit DepthAnythingImpl(DepthAnythingOptions o = {}) : options(std::move(o)) { reset(); }
  void reset() override;
  /// x: [B, 3, H, W] (normalised RGB, H and W multiples of 14) → [B, H, W]:
  /// disparity (relative) or metres (metric).
  torch::Tensor forward(const torch::Tensor& x);
  /// Multiply-adds ×2 of one forward at h × w (an estimate for the speed table).
  double gflops(int64_t h, int64_t w) const;
  int64_t num_parameters() const;
  DepthAnythingOptions options;
  DinoV2 pretrained{nullptr};
  DptHead depth_head{nullptr};
};
TORCH_MODULE(DepthAnything);

/// Loads an official Depth-Anything-V2 state dict (torch.save of
/// `model.state_dict()`, or a plain dict of the same keys) into `m`, strictly:
/// a file with missing, unexpected or differently shaped tensors is an
/// InputError naming the file and the keys.
void load_depth_anything_weights(DepthAnythingImpl& m, const std::string& path);

}  // namespace omnidist::model
