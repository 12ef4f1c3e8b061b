#pragma once
// The model-running evaluator: runs a model over a split (letterbox without
// augmentation, NMS with the eval.* settings), maps boxes back to original
// pixels, lets a distance estimator fill the distances and feeds the
// eval::MetricsEvaluator; and the scorer of external predictions files
// (docs/metrics.md). The trainer's validator is engine/validator.hpp.
//
//   auto lm = load_model_checkpoint("runs/y7-d/best.ckpt", torch::kCPU, /*fuse=*/true);  // checkpoint_loading.hpp
//   auto ds = data::Dataset::open("datasets/synth-loaf", "test");
//   EvalOptions o = EvalOptions::from_config(lm.cfg);
//   auto report = Evaluator(lm.model, o).run(ds, nullptr);
//   eval::write_report("runs/y7-d/eval", report, settings_json(o, ...));
#include <torch/torch.h>

#include <functional>
#include <string>
#include <vector>

#include "omnidist/core/config.hpp"
#include "omnidist/data/collate.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/core/json_io.hpp"
#include "omnidist/eval/distance_estimator.hpp"
#include "omnidist/eval/metrics.hpp"
#include "omnidist/eval/predictions.hpp"
#include "omnidist/model/yolo.hpp"

namespace omnidist::data {
class Loader;
}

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
  std::string distance = "learned";   ///< learned | geometric | depth-model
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

/// Decoded head output of one image after NMS ([n, 6 + E] in network pixels)
/// → detections in original pixels (letterbox undone, clipped to the image).
std::vector<eval::Detection> detections_from_nms(const torch::Tensor& dets, const data::LetterboxInfo& lb);
/// Shift images [B, 3, H, W] by dx network pixels along x (fractional: linear
/// blend); vacated columns take the letterbox grey 114.
torch::Tensor shift_images_x(const torch::Tensor& images, double dx);
/// The same for a BGR image (original pixels), border grey 114.
cv::Mat shift_image_x(const cv::Mat& bgr, double dx);

class Evaluator {
 public:
  Evaluator(model::Yolo model, EvalOptions opt, torch::Device device = torch::kCPU);
  /// Called per batch with the model output (e.g. to add validation losses).
  using BatchHook = std::function<void(const data::Batch&, const model::ModelOutput&)>;

  /// Score the model on a split. `estimator` null = the learned head.
  eval::MetricsReport run(const data::Dataset& ds, eval::DistanceEstimator* estimator);
  /// Same over an existing loader (no augmentation), e.g. the trainer's; the
  /// ground truth is the loader's (ImageInfo::original_objects).
  eval::MetricsReport run(data::Loader& loader, eval::DistanceEstimator* estimator, const BatchHook& hook = {});
  const EvalOptions& options() const { return opt_; }

 private:
  model::Yolo model_;
  EvalOptions opt_;
  torch::Device device_;
};

/// Score an external predictions file on a split (boxes in original pixels).
/// `estimator` null keeps the file's distances.
eval::MetricsReport evaluate_predictions(const data::Dataset& ds, const eval::PredictionMap& preds,
                                         const EvalOptions& o, eval::DistanceEstimator* estimator);

}  // namespace omnidist::engine
