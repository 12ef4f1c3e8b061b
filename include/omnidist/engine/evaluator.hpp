#pragma once
// The model-running evaluator: runs a model over a split (letterbox without
// augmentation, NMS with the eval.* settings), maps boxes back to original
// pixels, lets a distance estimator fill the distances and feeds the
// eval::MetricsEvaluator. Its settings are engine/eval_options.hpp; external
// predictions files are scored by engine/evaluate_predictions.hpp; the
// trainer's validator is engine/validator.hpp.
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

#include "omnidist/data/collate.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/loader.hpp"
#include "omnidist/engine/eval_options.hpp"
#include "omnidist/eval/distance_estimator.hpp"
#include "omnidist/eval/metrics.hpp"
#include "omnidist/model/yolo.hpp"

namespace omnidist::engine {

/// Decoded head output of one image after NMS ([n, layout.det_columns()] in
/// network pixels) → detections in original pixels (letterbox undone, clipped
/// to the image), with the distance and its scale where `layout` has them.
std::vector<eval::Detection> detections_from_nms(const torch::Tensor& dets, const data::LetterboxInfo& lb,
                                                 const model::AnchorLayout& layout);

/// The loader an evaluation reads a split with: `o`'s image size, batch and
/// workers, the model's largest `stride`, in order, without augmentation.
data::LoaderOptions eval_loader_options(const EvalOptions& o, int stride);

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

}  // namespace omnidist::engine
