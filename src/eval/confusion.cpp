#include "omnidist/eval/confusion.hpp"

#include <algorithm>
#include <tuple>

namespace omnidist::eval {

ConfusionMatrix::ConfusionMatrix(int nc, double conf, double iou)
    : nc_(nc), conf_(conf), iou_(iou), m_(size_t(nc + 1), std::vector<long>(size_t(nc + 1), 0)) {}

void ConfusionMatrix::process(const ImageRecord& rec) {
  std::vector<const Detection*> dets;
  for (const auto& d : rec.detections)
    if (d.score > conf_) dets.push_back(&d);
  const auto& gts = rec.truths;
  // Candidate pairs above the IoU threshold, best first; then each detection
  // and each ground truth keeps its first (best) pair, as YOLOv7's unique().
  std::vector<std::tuple<double, size_t, size_t>> cand;  // iou, gt, det
  for (size_t g = 0; g < gts.size(); ++g)
    for (size_t j = 0; j < dets.size(); ++j)
      if (double u = box_iou(*dets[j], gts[g]); u > iou_) cand.emplace_back(u, g, j);
  std::stable_sort(cand.begin(), cand.end(), [](auto& a, auto& b) { return std::get<0>(a) > std::get<0>(b); });
  std::vector<int> gt_of_det(dets.size(), -1), det_of_gt(gts.size(), -1);
  for (auto& [u, g, j] : cand)
    if (gt_of_det[j] < 0 && det_of_gt[g] < 0) gt_of_det[j] = int(g), det_of_gt[g] = int(j);
  auto clamp = [&](int c) { return (c >= 0 && c < nc_) ? c : nc_; };
  for (size_t g = 0; g < gts.size(); ++g) {
    const int tc = clamp(gts[g].cls);
    const int pc = det_of_gt[g] >= 0 ? clamp(dets[size_t(det_of_gt[g])]->cls) : nc_;
    ++m_[size_t(pc)][size_t(tc)];
  }
  for (size_t j = 0; j < dets.size(); ++j)
    if (gt_of_det[j] < 0) ++m_[size_t(clamp(dets[j]->cls))][size_t(nc_)];
}

std::vector<std::vector<double>> ConfusionMatrix::normalised() const {
  std::vector<std::vector<double>> out(m_.size(), std::vector<double>(m_.size(), 0.0));
  for (size_t c = 0; c < m_.size(); ++c) {
    long sum = 0;
    for (size_t r = 0; r < m_.size(); ++r) sum += m_[r][c];
    if (sum > 0)
      for (size_t r = 0; r < m_.size(); ++r) out[r][c] = double(m_[r][c]) / double(sum);
  }
  return out;
}

}  // namespace omnidist::eval
