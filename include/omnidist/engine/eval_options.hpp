#pragma once
// The evaluation settings (`eval.*`, data.imgsz/workers) and what they
// resolve to: metric options for a dataset, metrics.json's settings object,
// the group of a sample.
#include <string>
#include <vector>

#include "omnidist/core/config.hpp"
#include "omnidist/core/json_io.hpp"
#include "omnidist/data/dataset_config.hpp"
#include "omnidist/eval/distance_estimator.hpp"
#include "omnidist/eval/metrics.hpp"

namespace omnidist::engine {

/// The `eval.*` (and data.imgsz/workers) settings of a config.
struct EvalOptions {
  double conf = 0.001, iou = 0.65;
  int max_det = 300;
  bool multi_label = true;
  double match_iou = 0.5;
  std::vector<double> distance_bins;  ///< as configured ([] = 5 equal bins up to d_max)
  double shift_pp = 0;                ///< px along x, applied to the image before inference
  std::string group_by;               ///< "" or "condition"
  eval::DistanceSource distance = eval::DistanceSource::kLearned;  ///< eval.distance: learned | geometric | depth-model
  double interval_level = 0.9;        ///< nominal coverage of the distance intervals (eval.interval_level)
  std::string interval_groups = "none";  ///< none | distance: calibrate per bin of the predicted distance (eval.interval_groups)
  int imgsz = 512, batch = 8, workers = 2;
  bool progress = true;
  /// ConfigError naming the key for bad values (e.g. group_by other than
  /// condition); numeric ranges are the config's (core/config_ranges).
  static EvalOptions from_config(const Config& cfg);
  /// ConfigError for conf, iou, max_det, match_iou or batch outside its
  /// eval.* key's range (the table of core/config_ranges), e.g. in a struct
  /// filled in code; the Evaluator and evaluate_predictions call it.
  void check_ranges() const;
};

/// Metric settings for a dataset: its class names; bins from eval.distance_bins,
/// else the paper's bins of its preset (info.preset: loaf/ulm/boat), else 5
/// equal bins up to d_max.
eval::MetricsOptions metrics_options(const EvalOptions& o, const data::DatasetConfig& ds, double d_max);
/// The `settings` object of metrics.json for these options (callers add data/split/weights).
Json settings_json(const EvalOptions& o);
/// Group value of a sample for `group_by` ("" when grouping is off).
std::string group_of(const std::string& group_by, const std::string& condition);

}  // namespace omnidist::engine
