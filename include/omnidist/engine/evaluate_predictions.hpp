#pragma once
// Scoring an external predictions file (JSONL, boxes in original pixels) on
// a split, as the evaluator scores a model (docs/metrics.md).
#include "omnidist/data/dataset.hpp"
#include "omnidist/engine/eval_options.hpp"
#include "omnidist/eval/distance_estimator.hpp"
#include "omnidist/eval/metrics.hpp"
#include "omnidist/eval/predictions.hpp"

namespace omnidist::engine {

/// Score an external predictions file on a split (boxes in original pixels).
/// `estimator` null keeps the file's distances.
eval::MetricsReport evaluate_predictions(const data::Dataset& ds, const eval::PredictionMap& preds,
                                         const EvalOptions& o, eval::DistanceEstimator* estimator);

}  // namespace omnidist::engine
