#pragma once
// Plain (torch-free) records the metric code works on: one detection after
// NMS, one ground-truth object, and one image's worth of both. Boxes are
// corner boxes in pixels of the ORIGINAL image (continuous coordinates, the
// image spans [0, W] x [0, H]).
#include <algorithm>
#include <string>
#include <vector>

namespace omnidist::eval {

struct Detection {
  float x1 = 0, y1 = 0, x2 = 0, y2 = 0;
  float score = 0;
  int cls = 0;
  float distance = -1;  ///< metres; < 0 when the detector gives none
  /// The distance head's scale b (Laplace b or Gaussian σ) in normalised
  /// distance units (model/anchor_layout.hpp); < 0 when the head has none.
  float distance_scale = -1;
  /// A calibrated interval [lo, hi] in metres (eval/distance_interval.hpp); lo < 0: none.
  float distance_lo = -1, distance_hi = -1;
  /// The calibrated standard deviation of the distance (m): half the 68.27 %
  /// interval for a Normal head, √2 times the calibrated scale for a Laplace
  /// head; the tracker's range filter takes it as measurement noise; < 0: none.
  float distance_sigma = -1;
  bool has_interval() const { return distance_lo >= 0; }
};

struct GroundTruth {
  int cls = 0;
  float x1 = 0, y1 = 0, x2 = 0, y2 = 0;
  float distance = -1;  ///< metres; -1 unknown
  bool has_distance() const { return distance >= 0; }
};

/// One image of the evaluation stream.
struct ImageRecord {
  std::string image;  ///< stem (the key of labels, meta and predictions)
  std::string group;  ///< value of the group-by column (e.g. `condition`); "" = none
  std::vector<Detection> detections;
  std::vector<GroundTruth> truths;
};

/// Intersection over union of two corner boxes (0 when either is empty).
inline double box_iou(double ax1, double ay1, double ax2, double ay2, double bx1, double by1, double bx2,
                      double by2) {
  const double iw = std::min(ax2, bx2) - std::max(ax1, bx1);
  const double ih = std::min(ay2, by2) - std::max(ay1, by1);
  if (iw <= 0 || ih <= 0) return 0.0;
  const double inter = iw * ih;
  const double uni = (ax2 - ax1) * (ay2 - ay1) + (bx2 - bx1) * (by2 - by1) - inter;
  return uni > 0 ? inter / uni : 0.0;
}
inline double box_iou(const Detection& d, const GroundTruth& g) {
  return box_iou(d.x1, d.y1, d.x2, d.y2, g.x1, g.y1, g.x2, g.y2);
}

}  // namespace omnidist::eval
