#include "omnidist/eval/nms.hpp"

#include <algorithm>
#include <numeric>

#include "omnidist/core/error.hpp"
#include "omnidist/model/box_ops.hpp"

namespace omnidist::eval {

using model::box_iou;
using model::xywh2xyxy;

torch::Tensor nms(const torch::Tensor& boxes_in, const torch::Tensor& scores_in, double iou_thres) {
  const int64_t n = boxes_in.size(0);
  if (n == 0) return torch::empty({0}, torch::kLong);
  auto boxes = boxes_in.detach().to(torch::kCPU, torch::kFloat).contiguous();
  auto scores = scores_in.detach().to(torch::kCPU, torch::kFloat).contiguous();
  auto order = std::get<1>(scores.sort(/*stable=*/true, 0, /*descending=*/true)).contiguous();
  const float* b = boxes.data_ptr<float>();
  const int64_t* ord = order.data_ptr<int64_t>();
  std::vector<float> area(n);
  for (int64_t i = 0; i < n; ++i)
    area[i] = std::max(0.f, b[4 * i + 2] - b[4 * i]) * std::max(0.f, b[4 * i + 3] - b[4 * i + 1]);
  std::vector<char> removed(n, 0);
  std::vector<int64_t> keep;
  for (int64_t oi = 0; oi < n; ++oi) {
    const int64_t i = ord[oi];
    if (removed[i]) continue;
    keep.push_back(i);
    const float ix1 = b[4 * i], iy1 = b[4 * i + 1], ix2 = b[4 * i + 2], iy2 = b[4 * i + 3];
    for (int64_t oj = oi + 1; oj < n; ++oj) {
      const int64_t j = ord[oj];
      if (removed[j]) continue;
      const float w = std::min(ix2, b[4 * j + 2]) - std::max(ix1, b[4 * j]);
      const float h = std::min(iy2, b[4 * j + 3]) - std::max(iy1, b[4 * j + 1]);
      if (w <= 0.f || h <= 0.f) continue;
      const float inter = w * h;
      if (inter / (area[i] + area[j] - inter) > iou_thres) removed[j] = 1;
    }
  }
  return torch::tensor(keep, torch::kLong).to(boxes_in.device());
}

std::vector<torch::Tensor> non_max_suppression(const torch::Tensor& pred, const model::AnchorLayout& layout,
                                               const NmsOptions& o) {
  OD_CHECK(pred.dim() == 3 && pred.size(2) == layout.no(), "non_max_suppression: expected [B, A, ", layout.no(),
           "] (", layout.describe(), "), got ", pred.sizes());
  return non_max_suppression(pred, layout.nc(), o);
}

std::vector<torch::Tensor> non_max_suppression(const torch::Tensor& pred, int64_t nc, const NmsOptions& o) {
  using L = model::AnchorLayout;
  OD_CHECK(pred.dim() == 3, "non_max_suppression: expected [B, A, no], got ", pred.sizes());
  const int64_t no = pred.size(2);
  OD_CHECK(nc >= 1 && no >= L::kCls + nc, "non_max_suppression: ", no, " outputs cannot hold box, obj and ", nc,
           " classes");
  const int64_t E = no - L::kCls - nc, det_cols = L::kDetExtras + E;
  std::vector<torch::Tensor> out;
  for (int64_t bi = 0; bi < pred.size(0); ++bi) {
    auto x = pred[bi];
    x = x.index({x.select(1, L::kObj) > o.conf_thres()});
    if (x.size(0) == 0) {
      out.push_back(torch::zeros({0, det_cols}, pred.options()));
      continue;
    }
    // Score = obj·cls; a single-class model has no trained cls (cls loss off), so obj alone.
    auto obj = x.narrow(1, L::kObj, 1);
    auto cls = nc == 1 ? obj : x.narrow(1, L::kCls, nc) * obj;
    auto box = xywh2xyxy(x.narrow(1, L::kBox, 4));
    auto extras = x.narrow(1, L::kCls + nc, E);
    torch::Tensor dets;
    if (o.multi_label() && nc > 1) {
      auto ij = (cls > o.conf_thres()).nonzero();
      auto i = ij.select(1, 0), j = ij.select(1, 1);
      dets = torch::cat({box.index_select(0, i), cls.index({i, j}).unsqueeze(1), j.unsqueeze(1).to(x.dtype()),
                         extras.index_select(0, i)},
                        1);
    } else {
      auto [conf, j] = cls.max(1, /*keepdim=*/true);
      dets = torch::cat({box, conf, j.to(x.dtype()), extras}, 1);
      dets = dets.index({conf.view(-1) > o.conf_thres()});
    }
    const int64_t n = dets.size(0);
    if (n == 0) {
      out.push_back(torch::zeros({0, det_cols}, pred.options()));
      continue;
    }
    if (n > o.max_nms()) {
      auto idx = std::get<1>(dets.select(1, L::kDetScore).topk(o.max_nms()));
      dets = dets.index_select(0, idx);
    }
    auto offset = o.agnostic() ? torch::zeros({dets.size(0), 1}, dets.options())
                               : dets.narrow(1, L::kDetClass, 1) * o.class_offset();
    auto keep = nms(dets.narrow(1, 0, 4) + offset, dets.select(1, L::kDetScore), o.iou_thres());
    if (keep.size(0) > o.max_det()) keep = keep.narrow(0, 0, o.max_det());
    out.push_back(dets.index_select(0, keep));
  }
  return out;
}

}  // namespace omnidist::eval
