#pragma once
// Detection ↔ ground-truth matching of one image, as YOLOv7's test.py does it
// (docs/metrics.md "Matching"):
//   detections are visited in descending score; each takes the same-class
//   ground truth of highest IoU; when that IoU > `iou_min` and the ground truth
//   is still free, the pair is made (else the detection stays unmatched — it
//   does not fall back to its second-best ground truth). The detection is a
//   true positive at threshold t when its pair's IoU > t.
#include <vector>

#include "omnidist/eval/detection.hpp"

namespace omnidist::eval {

/// The ten COCO thresholds 0.50:0.05:0.95.
std::vector<double> coco_iou_thresholds();

struct ImageMatch {
  std::vector<int> gt;        ///< per detection: matched ground-truth index, -1 none
  std::vector<double> iou;    ///< per detection: IoU with the matched ground truth (0 if none)
  /// per detection × threshold: true positive flags (row-major [n_det][n_thr])
  std::vector<std::vector<bool>> tp;
};

/// Match `dets` against `gts` (indices refer to the vectors as given, whatever
/// their order). `iou_min` is the pairing threshold (YOLOv7: iouv[0] = 0.5).
ImageMatch match_image(const std::vector<Detection>& dets, const std::vector<GroundTruth>& gts,
                       const std::vector<double>& thresholds, double iou_min);

}  // namespace omnidist::eval
