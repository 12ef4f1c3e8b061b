#include "omnidist/loss/box_iou.hpp"

#include <cmath>

namespace omnidist::loss {

using torch::indexing::Slice;

torch::Tensor xywh_to_xyxy(const torch::Tensor& b) {
  auto xy = b.index({Slice(), Slice(0, 2)}), wh = b.index({Slice(), Slice(2, 4)}) / 2;
  return torch::cat({xy - wh, xy + wh}, 1);
}

torch::Tensor box_iou(const torch::Tensor& a, const torch::Tensor& b) {
  auto area = [](const torch::Tensor& x) {
    return (x.select(1, 2) - x.select(1, 0)) * (x.select(1, 3) - x.select(1, 1));
  };
  auto lt = torch::max(a.index({Slice(), torch::indexing::None, Slice(0, 2)}), b.index({Slice(), Slice(0, 2)}));
  auto rb = torch::min(a.index({Slice(), torch::indexing::None, Slice(2, 4)}), b.index({Slice(), Slice(2, 4)}));
  auto inter = (rb - lt).clamp_min(0).prod(2);
  return inter / (area(a).unsqueeze(1) + area(b).unsqueeze(0) - inter);
}

torch::Tensor ciou_xywh(const torch::Tensor& p, const torch::Tensor& t, double eps) {
  auto px1 = p.select(1, 0) - p.select(1, 2) / 2, px2 = p.select(1, 0) + p.select(1, 2) / 2;
  auto py1 = p.select(1, 1) - p.select(1, 3) / 2, py2 = p.select(1, 1) + p.select(1, 3) / 2;
  auto tx1 = t.select(1, 0) - t.select(1, 2) / 2, tx2 = t.select(1, 0) + t.select(1, 2) / 2;
  auto ty1 = t.select(1, 1) - t.select(1, 3) / 2, ty2 = t.select(1, 1) + t.select(1, 3) / 2;
  auto inter = (torch::min(px2, tx2) - torch::max(px1, tx1)).clamp_min(0) *
               (torch::min(py2, ty2) - torch::max(py1, ty1)).clamp_min(0);
  auto w1 = px2 - px1, h1 = py2 - py1 + eps, w2 = tx2 - tx1, h2 = ty2 - ty1 + eps;
  auto uni = w1 * h1 + w2 * h2 - inter + eps;
  auto iou = inter / uni;
  auto cw = torch::max(px2, tx2) - torch::min(px1, tx1);
  auto ch = torch::max(py2, ty2) - torch::min(py1, ty1);
  auto c2 = cw.pow(2) + ch.pow(2) + eps;
  auto rho2 = ((tx1 + tx2 - px1 - px2).pow(2) + (ty1 + ty2 - py1 - py2).pow(2)) / 4;
  auto v = (4 / (M_PI * M_PI)) * (torch::atan(w2 / h2) - torch::atan(w1 / h1)).pow(2);
  torch::Tensor alpha;
  {
    torch::NoGradGuard ng;
    alpha = v / (v - iou + (1 + eps));
  }
  return iou - (rho2 / c2 + v * alpha);
}

}  // namespace omnidist::loss
