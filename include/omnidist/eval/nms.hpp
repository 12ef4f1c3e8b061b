#pragma once
// Batched, class-aware non-maximum suppression written here (no torchvision),
// carrying the extra outputs (distance first) through to the detections.
//
//   auto dets = non_max_suppression(out.decoded, net->layout(), NmsOptions().conf_thres(0.001));
//   // dets[b]: [n, layout.det_columns()] = x1 y1 x2 y2 score class extras...
#include <torch/torch.h>

#include <vector>

#include "omnidist/model/anchor_layout.hpp"

namespace omnidist::eval {

struct NmsOptions {
  TORCH_ARG(double, conf_thres) = 0.25;  ///< on obj·cls (on obj alone when nc == 1)
  TORCH_ARG(double, iou_thres) = 0.45;
  TORCH_ARG(bool, multi_label) = false;  ///< one detection per class above conf_thres
  TORCH_ARG(bool, agnostic) = false;     ///< suppress across classes
  TORCH_ARG(int64_t, max_det) = 300;
  TORCH_ARG(int64_t, max_nms) = 30000;   ///< boxes fed to NMS at most (highest scores)
  TORCH_ARG(double, class_offset) = 4096;  ///< per-class box shift (official max_wh)
};

/// Greedy NMS on xyxy boxes: indices of kept boxes, by decreasing score.
torch::Tensor nms(const torch::Tensor& boxes_xyxy, const torch::Tensor& scores, double iou_thres);

/// `pred`: [B, A, layout.no()] decoded head output (cx cy w h px, obj, cls σ,
/// extras). Returns per image a [n, layout.det_columns()] float tensor on
/// pred's device: x1 y1 x2 y2 score class, then the extras in layout order.
std::vector<torch::Tensor> non_max_suppression(const torch::Tensor& pred, const model::AnchorLayout& layout,
                                               const NmsOptions& o = NmsOptions());
/// The same for a producer that tells only its class count: whatever
/// follows the class scores is carried through as it is.
std::vector<torch::Tensor> non_max_suppression(const torch::Tensor& pred, int64_t nc,
                                               const NmsOptions& o = NmsOptions());

}  // namespace omnidist::eval
