#pragma once
// Box conversions and overlaps on [N, 4] tensors (any float dtype, any
// device). Shared by the loss (bbox_ciou is differentiable: the box term) and
// by evaluation (NMS, matching).
#include <torch/torch.h>

namespace omnidist::model {

/// cx, cy, w, h → x1, y1, x2, y2 (last dimension of size 4).
torch::Tensor xywh2xyxy(const torch::Tensor& b);
/// x1, y1, x2, y2 → cx, cy, w, h.
torch::Tensor xyxy2xywh(const torch::Tensor& b);
/// Pairwise IoU of xyxy boxes: [N, 4] × [M, 4] → [N, M].
torch::Tensor box_iou(const torch::Tensor& a, const torch::Tensor& b);
/// Element-wise Complete-IoU of matching rows of two [N, 4] xywh tensors → [N]
/// (official bbox_iou(..., x1y1x2y2=False, CIoU=True), eps 1e-7; α without grad).
torch::Tensor bbox_ciou(const torch::Tensor& box1_xywh, const torch::Tensor& box2_xywh, double eps = 1e-7);
/// Element-wise IoU of matching rows of two [N, 4] xywh tensors → [N].
torch::Tensor bbox_iou_xywh(const torch::Tensor& box1_xywh, const torch::Tensor& box2_xywh, double eps = 1e-7);

}  // namespace omnidist::model
