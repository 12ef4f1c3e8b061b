#pragma once
// Detection confusion matrix as YOLOv7's utils/metrics.py ConfusionMatrix
// builds it: detections above `conf` are paired class-agnostically with the
// ground truths they overlap by IoU > `iou` (highest IoU first, each
// detection and each ground truth used once). Rows are predicted classes,
// columns true classes; index nc is "background": row nc counts missed
// ground truths, column nc detections with no ground truth.
#include <vector>

#include "omnidist/eval/detection.hpp"

namespace omnidist::eval {

class ConfusionMatrix {
 public:
  explicit ConfusionMatrix(int nc, double conf = 0.25, double iou = 0.45);
  void process(const ImageRecord& rec);
  /// Counts [nc + 1][nc + 1], [predicted][true].
  const std::vector<std::vector<long>>& counts() const { return m_; }
  /// Each column divided by its sum (YOLOv7's plot normalisation); empty columns stay 0.
  std::vector<std::vector<double>> normalised() const;
  int nc() const { return nc_; }

 private:
  int nc_;
  double conf_, iou_;
  std::vector<std::vector<long>> m_;
};

}  // namespace omnidist::eval
