#pragma once
// Average precision, precision and recall per class, as YOLOv7's
// utils/metrics.py (ap_per_class, compute_ap) computes them; see
// docs/metrics.md for the formulas. Plain C++, no torch.
#include <vector>

namespace omnidist::eval {

/// numpy.interp: piecewise-linear interpolation of (xp, fp) at x; xp must be
/// non-decreasing (repeated values allowed: the last of a run is used, as
/// numpy does); x < xp[0] gives `left`, x > xp.back() gives `right`.
double np_interp(double x, const std::vector<double>& xp, const std::vector<double>& fp, double left,
                 double right);
/// numpy.trapz(y, x).
double trapz(const std::vector<double>& y, const std::vector<double>& x);
/// numpy.linspace(a, b, n).
std::vector<double> linspace(double a, double b, int n);

/// AP of one recall/precision curve (detections in descending confidence):
/// sentinels recall [0, r..., r_last + 0.01], precision [1, p..., 0], the
/// precision envelope (running maximum from the right), then the trapezoid
/// integral of its interpolation at 101 recall points 0, 0.01, ..., 1.
/// `mrec`/`mpre` (optional) receive the sentinel curve and its envelope.
double compute_ap(const std::vector<double>& recall, const std::vector<double>& precision,
                  std::vector<double>* mrec = nullptr, std::vector<double>* mpre = nullptr);

struct ClassAP {
  int cls = 0;
  long n_gt = 0, n_pred = 0;
  std::vector<double> ap;  ///< per IoU threshold
  double precision = 0, recall = 0, f1 = 0;  ///< at the overall best confidence
  std::vector<double> p_curve, r_curve, f1_curve;  ///< on the 1000-point confidence grid
  std::vector<double> pr_curve;  ///< precision (envelope) at the 1000 recall points, IoU 0.5
};

struct APResult {
  std::vector<ClassAP> classes;  ///< classes with ground truth, ascending id
  std::vector<double> grid;      ///< linspace(0, 1, 1000): confidence (P/R/F1) and recall (PR) axis
  int best_index = 0;            ///< grid index of maximal mean F1
  double best_conf = 0;          ///< grid[best_index]
  double mp = 0, mr = 0, map50 = 0, map50_95 = 0;
};

/// `tp`: per detection, one flag per IoU threshold (all rows the same length
/// ≥ 1); `conf`, `pred_cls`: per detection; `target_cls`: per ground truth.
/// Classes are those present in `target_cls` (YOLOv7: a class with
/// predictions but no ground truth is not scored). A class with ground truth
/// and no prediction scores 0 everywhere. When no detection is a true
/// positive at any threshold, everything is 0 (test.py's `stats[0].any()`).
APResult ap_per_class(const std::vector<std::vector<bool>>& tp, const std::vector<double>& conf,
                      const std::vector<int>& pred_cls, const std::vector<int>& target_cls);

}  // namespace omnidist::eval
