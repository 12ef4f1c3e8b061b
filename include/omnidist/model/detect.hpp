#pragma once
// The YOLO detection head (official Detect / IDetect) with E extra outputs per
// anchor appended after the class scores, laid out per anchor as
// [x, y, w, h, obj, cls_0..cls_{nc-1}, extra_0..extra_{E-1}] (model/anchor_layout.hpp).
//
//   Detect d(DetectOptions(1, {{10,13,16,30,33,23}, ...}, {128, 256, 512}).extras(1));
#include <torch/torch.h>

#include <vector>

#include "omnidist/model/anchor_layout.hpp"
#include "omnidist/model/modules.hpp"

namespace omnidist::model {

struct DetectOptions {
  DetectOptions(int64_t nc, std::vector<std::vector<double>> anchors, std::vector<int64_t> ch)
      : nc_(nc), anchors_(std::move(anchors)), ch_(std::move(ch)) {}
  TORCH_ARG(int64_t, nc);
  TORCH_ARG(std::vector<std::vector<double>>, anchors);  ///< per level w,h pairs in pixels
  TORCH_ARG(std::vector<int64_t>, ch);                   ///< input channels per level
  TORCH_ARG(std::vector<double>, strides) = std::vector<double>{8, 16, 32};
  TORCH_ARG(int64_t, extras) = 0;   ///< E extra outputs per anchor
  TORCH_ARG(bool, implicit) = false;  ///< IDetect: ImplicitA before, ImplicitM after m
  /// Rows (0..no−1, in every anchor) computed from features without gradient:
  /// their loss trains those rows of m (and ImplicitM), not the network below.
  TORCH_ARG(std::vector<int64_t>, detached_rows) = {};
};

/// Detect / IDetect. forward() returns the raw logits per level, each
/// [B, na, ny, nx, no]; decode() turns them into [B, A, no] boxes in pixels.
class DetectImpl : public torch::nn::Cloneable<DetectImpl> {
 public:
  explicit DetectImpl(DetectOptions o) : options(std::move(o)) { reset(); }
  void reset() override;
  std::vector<torch::Tensor> forward(const std::vector<torch::Tensor>& xs);
  /// sigmoid on everything; xy = (2σ − 0.5 + grid)·stride, wh = (2σ)²·anchor.
  /// Extras stay as sigmoid outputs (the model maps the distance to metres).
  torch::Tensor decode(const std::vector<torch::Tensor>& levels) const;
  /// Official bias init: obj += log(8/(640/s)²), cls += log(0.6/(nc−0.99)).
  void initialize_biases();
  /// Folds ImplicitA/ImplicitM into m (no-op for Detect); removes ia/im.
  void fuse();
  bool fused() const { return fused_; }
  double flops(const std::vector<std::pair<int64_t, int64_t>>& hw) const;

  int64_t nl() const { return int64_t(options.anchors().size()); }
  int64_t na() const { return int64_t(options.anchors()[0].size() / 2); }
  int64_t no() const { return AnchorLayout::kCls + options.nc() + options.extras(); }

  DetectOptions options;
  torch::nn::ModuleList m{nullptr}, ia{nullptr}, im{nullptr};
  torch::Tensor anchors;      ///< buffer [nl, na, 2] in grid units (pixels / stride), as official
  torch::Tensor anchor_grid;  ///< buffer [nl, 1, na, 1, 1, 2] in pixels, as official

 private:
  bool fused_ = false;
};
TORCH_MODULE(Detect);

}  // namespace omnidist::model
