#pragma once
// Loss gains: YOLOv7's absolute gains (box/obj/cls scaled by the number of
// levels, classes and image size as its train.py does) plus the distance and
// camera-height terms, either as absolute gains or as the paper's fractions
// of the total weight. See docs/training.md for the formulas.
#include <string>
#include <vector>

namespace omnidist {
class Config;
}

namespace omnidist::loss {

struct LossWeights {
  double box = 0.05, obj = 0.7, cls = 0.3, dist = 0.05, height = 0.05;
  /// Sum of the gains of the terms that are active.
  double total(bool cls_active, bool dist_active, bool height_active) const;
  /// The gains in LossItems::names() order (box, obj, cls, dist, height).
  std::vector<double> per_term() const { return {box, obj, cls, dist, height}; }
};

struct WeightInputs {
  double box = 0.05, obj = 0.7, cls = 0.3, dist = 0.05, height = 0.05;
  double dist_fraction = -1, height_fraction = -1;  // < 0: use absolute gains
  int nc = 1, nl = 3, imgsz = 640;
  bool distance = true, camera_height = false;
  /// The `hyp.*` gains and fractions; the model's shape (nc, nl, imgsz,
  /// distance, camera_height) is the caller's to set.
  static WeightInputs from_config(const Config& cfg);
};

/// YOLOv7 scaling (box·3/nl, cls·nc/80·3/nl, obj·(imgsz/640)²·3/nl), then, when
/// a fraction f is given, λ_dist = f·S and the detector gains are multiplied
/// by (1 − Σf), where S is the sum of the active scaled detector gains; so
/// λ_dist / Σλ = f exactly and Σλ = S.
LossWeights resolve_weights(const WeightInputs& in);

}  // namespace omnidist::loss
