#pragma once
// Detectron2-style evaluators over one stream of per-image (detections,
// ground truth) records: reset(), process(record), evaluate(). Detection AP,
// distance errors (overall, per class, per distance bin) and groups (e.g. the
// `condition` column of meta/) are computed from the same matching.
// Plain C++, no torch: the model-running side lives in engine/evaluator.hpp.
//
//   MetricsEvaluator ev(opts);
//   for (auto& rec : records) ev.process(rec);
//   MetricsReport r = ev.evaluate();   // r.overall.map50, r.overall.distance.abs_err ...
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "omnidist/eval/ap.hpp"
#include "omnidist/eval/confusion.hpp"
#include "omnidist/eval/detection.hpp"
#include "omnidist/eval/distance_errors.hpp"
#include "omnidist/eval/distance_interval.hpp"
#include "omnidist/eval/matching.hpp"

namespace omnidist::eval {

struct MetricsOptions {
  std::vector<std::string> names;                      ///< class names; nc = names.size()
  std::vector<double> iou_thresholds = coco_iou_thresholds();
  double match_iou = 0.5;            ///< pairing IoU (strict >) of the distance errors
  std::vector<double> distance_bins;  ///< resolved edges (resolve_distance_bins); empty = no bins
  bool grouped = false;               ///< also evaluate per ImageRecord::group
};

struct ClassMetrics {
  int cls = 0;
  std::string name;
  long n_gt = 0, n_pred = 0;
  bool scored = false;  ///< has ground truth: part of the class means (YOLOv7)
  double precision = 0, recall = 0, map50 = 0, map50_95 = 0;
  DistanceErrors distance;
  long n_images = 0;  ///< images with at least one label of the class
};

struct BinMetrics {
  double lo = 0, hi = 0;
  std::string label;
  DistanceErrors distance;  ///< pairs whose ground-truth distance falls in the bin
};

/// Everything about one stream (the whole split, or one group).
struct Metrics {
  long n_images = 0, n_gt = 0, n_pred = 0, n_gt_distance = 0;
  double precision = 0, recall = 0, map50 = 0, map50_95 = 0;
  double best_conf = 0;  ///< confidence of maximal mean F1 (P and R are taken there)
  DistanceErrors distance;
  std::vector<ClassMetrics> per_class;  ///< every class of `names`
  std::vector<BinMetrics> per_bin;
  APResult ap;  ///< curves for the plots
};

struct MetricsReport {
  MetricsOptions options;
  Metrics overall;
  std::map<std::string, Metrics> groups;  ///< only when options.grouped
  std::vector<MatchedPair> pairs;         ///< every matched pair (per_image.csv)
  std::vector<std::vector<long>> confusion;  ///< [nc + 1][nc + 1] counts, [predicted][true] (ConfusionMatrix)
  /// The calibrated intervals' scores, when the model has a distance-scale
  /// head and a calibration (set by the caller: eval/distance_interval.hpp).
  std::optional<IntervalMetrics> intervals;
};

/// Collects YOLOv7's stats (tp, conf, pred_cls, target_cls) and scores them.
class DetectionEvaluator {
 public:
  explicit DetectionEvaluator(int nc) : nc_(nc) {}
  void reset();
  /// `m` must be the matching at the AP thresholds (match_image(..., thr, thr[0])).
  void process(const ImageRecord& rec, const ImageMatch& m);
  /// Fills the detection fields of `out` (and the per-class rows' AP, P, R).
  void evaluate(Metrics& out, const std::vector<std::string>& names) const;

 private:
  int nc_;
  long n_images_ = 0;
  std::vector<std::vector<bool>> tp_;
  std::vector<double> conf_;
  std::vector<int> pred_cls_, target_cls_;
  std::vector<long> images_of_class_;  ///< per class: images with a label of it
};

/// Collects matched pairs and ground-truth distances; scores distance errors.
class DistanceEvaluator {
 public:
  explicit DistanceEvaluator(std::vector<double> bins) : bins_(std::move(bins)) {}
  void reset();
  /// `m`: the matching at the distance pairing IoU.
  void process(const ImageRecord& rec, const ImageMatch& m);
  /// Fills distance, per_bin, n_gt_distance and the per-class distance errors.
  void evaluate(Metrics& out) const;
  const std::vector<MatchedPair>& pairs() const { return pairs_; }

 private:
  std::vector<double> bins_;
  std::vector<MatchedPair> pairs_;
  std::vector<float> gt_distances_;
  std::vector<int> gt_classes_;
};

/// Detection + distance evaluators overall and per group.
class MetricsEvaluator {
 public:
  explicit MetricsEvaluator(MetricsOptions opt);
  void reset();
  /// Checks class ids (Error naming the image when one is out of range).
  void process(const ImageRecord& rec);
  MetricsReport evaluate() const;
  const MetricsOptions& options() const { return opt_; }

 private:
  struct Stream {
    DetectionEvaluator det;
    DistanceEvaluator dist;
  };
  Stream make_stream() const;
  MetricsOptions opt_;
  Stream all_;
  ConfusionMatrix confusion_;
  std::map<std::string, Stream> groups_;
};

}  // namespace omnidist::eval
