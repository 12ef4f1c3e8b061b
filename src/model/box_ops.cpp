#include "omnidist/model/box_ops.hpp"

#include <cmath>

namespace omnidist::model {

torch::Tensor xywh2xyxy(const torch::Tensor& b) {
  auto xy = b.narrow(-1, 0, 2), half = b.narrow(-1, 2, 2) / 2;
  return torch::cat({xy - half, xy + half}, -1);
}

torch::Tensor xyxy2xywh(const torch::Tensor& b) {
  auto p1 = b.narrow(-1, 0, 2), p2 = b.narrow(-1, 2, 2);
  return torch::cat({(p1 + p2) / 2, p2 - p1}, -1);
}

torch::Tensor box_iou(const torch::Tensor& a, const torch::Tensor& b) {
  auto area = [](const torch::Tensor& x) {
    return (x.select(1, 2) - x.select(1, 0)) * (x.select(1, 3) - x.select(1, 1));
  };
  auto lt = torch::max(a.unsqueeze(1).narrow(2, 0, 2), b.unsqueeze(0).narrow(2, 0, 2));
  auto rb = torch::min(a.unsqueeze(1).narrow(2, 2, 2), b.unsqueeze(0).narrow(2, 2, 2));
  auto wh = (rb - lt).clamp_min(0);
  auto inter = wh.select(2, 0) * wh.select(2, 1);
  return inter / (area(a).unsqueeze(1) + area(b).unsqueeze(0) - inter);
}

namespace {
struct Corners {
  torch::Tensor x1, y1, x2, y2;
};
Corners corners(const torch::Tensor& b) {
  auto cx = b.select(-1, 0), cy = b.select(-1, 1), w = b.select(-1, 2), h = b.select(-1, 3);
  return {cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2};
}
}  // namespace

torch::Tensor bbox_iou_xywh(const torch::Tensor& box1, const torch::Tensor& box2, double eps) {
  auto a = corners(box1), b = corners(box2);
  auto inter = (torch::min(a.x2, b.x2) - torch::max(a.x1, b.x1)).clamp_min(0) *
               (torch::min(a.y2, b.y2) - torch::max(a.y1, b.y1)).clamp_min(0);
  auto w1 = a.x2 - a.x1, h1 = a.y2 - a.y1 + eps, w2 = b.x2 - b.x1, h2 = b.y2 - b.y1 + eps;
  return inter / (w1 * h1 + w2 * h2 - inter + eps);
}

torch::Tensor bbox_ciou(const torch::Tensor& box1, const torch::Tensor& box2, double eps) {
  auto a = corners(box1), b = corners(box2);
  auto inter = (torch::min(a.x2, b.x2) - torch::max(a.x1, b.x1)).clamp_min(0) *
               (torch::min(a.y2, b.y2) - torch::max(a.y1, b.y1)).clamp_min(0);
  auto w1 = a.x2 - a.x1, h1 = a.y2 - a.y1 + eps, w2 = b.x2 - b.x1, h2 = b.y2 - b.y1 + eps;
  auto iou = inter / (w1 * h1 + w2 * h2 - inter + eps);
  auto cw = torch::max(a.x2, b.x2) - torch::min(a.x1, b.x1);  // enclosing box
  auto ch = torch::max(a.y2, b.y2) - torch::min(a.y1, b.y1);
  auto c2 = cw.pow(2) + ch.pow(2) + eps;
  auto rho2 = ((b.x1 + b.x2 - a.x1 - a.x2).pow(2) + (b.y1 + b.y2 - a.y1 - a.y2).pow(2)) / 4;
  auto v = (4.0 / (M_PI * M_PI)) * (torch::atan(w2 / (h2 + eps)) - torch::atan(w1 / h1)).pow(2);
  torch::Tensor alpha;
  {
    torch::NoGradGuard ng;
    alpha = v / (v - iou + (1 + eps));
  }
  return iou - (rho2 / c2 + v * alpha);
}

}  // namespace omnidist::model
