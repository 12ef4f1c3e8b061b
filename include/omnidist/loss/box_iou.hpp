#pragma once
// Differentiable box overlaps used by the loss and the OTA assigner.
#include <torch/torch.h>

namespace omnidist::loss {

/// [n,4] cx,cy,w,h -> x1,y1,x2,y2
torch::Tensor xywh_to_xyxy(const torch::Tensor& b);
/// Pairwise IoU, [n,4] x [m,4] xyxy -> [n,m].
torch::Tensor box_iou(const torch::Tensor& a, const torch::Tensor& b);
/// Element-wise complete IoU (Zheng et al. 2020) of [n,4] cx,cy,w,h boxes:
/// IoU − ρ²/c² − αv, v = 4/π²(atan(w2/h2) − atan(w1/h1))², α = v/(v − IoU + 1 + eps),
/// α without gradient, as YOLOv7 does.
torch::Tensor ciou_xywh(const torch::Tensor& pred, const torch::Tensor& target, double eps = 1e-7);

}  // namespace omnidist::loss
