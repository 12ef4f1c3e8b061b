#include "omnidist/eval/matching.hpp"

#include <algorithm>
#include <numeric>

namespace omnidist::eval {

std::vector<double> coco_iou_thresholds() {
  std::vector<double> t(10);
  for (int i = 0; i < 10; ++i) t[i] = 0.5 + 0.05 * i;
  return t;
}

ImageMatch match_image(const std::vector<Detection>& dets, const std::vector<GroundTruth>& gts,
                       const std::vector<double>& thresholds, double iou_min) {
  const size_t n = dets.size();
  ImageMatch m;
  m.gt.assign(n, -1);
  m.iou.assign(n, 0.0);
  m.tp.assign(n, std::vector<bool>(thresholds.size(), false));
  if (n == 0 || gts.empty()) return m;

  // NMS output is already in descending score; external predictions may not
  // be, so sort (stable: ties keep their file order, as torch's sort would
  // keep NMS order).
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return dets[a].score > dets[b].score; });

  std::vector<bool> taken(gts.size(), false);
  for (size_t k : order) {
    const Detection& d = dets[k];
    int best = -1;
    double best_iou = -1;
    // torch's max(1) returns the first index of the maximum.
    for (size_t g = 0; g < gts.size(); ++g) {
      if (gts[g].cls != d.cls) continue;
      const double v = box_iou(d, gts[g]);
      if (v > best_iou) {
        best_iou = v;
        best = static_cast<int>(g);
      }
    }
    if (best < 0 || !(best_iou > iou_min) || taken[best]) continue;
    taken[best] = true;
    m.gt[k] = best;
    m.iou[k] = best_iou;
    for (size_t t = 0; t < thresholds.size(); ++t) m.tp[k][t] = best_iou > thresholds[t];
  }
  return m;
}

}  // namespace omnidist::eval
