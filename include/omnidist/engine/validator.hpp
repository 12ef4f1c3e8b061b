#pragma once
// The trainer's validators: what a validation pass measures and the fitness
// that picks best.ckpt.
#include "omnidist/engine/trainer.hpp"

namespace omnidist::eval {
struct Metrics;
}

namespace omnidist::engine {

/// The default validator: detection metrics and distance errors on the val
/// loader with the EMA model, plus the validation losses. Values:
/// val/box ... val/total, metrics/precision, metrics/recall, metrics/map50,
/// metrics/map50_95, metrics/abs_err, metrics/w_err; fitness =
/// 0.1·map50 + 0.9·map50_95 + train.fitness_dist_weight·(1 − min(1, abs_err/d_max)).
/// Draws val_batch0..2_labels/_pred.jpg when train.plots is on.
ValMetrics validate_metrics(Trainer& t);
/// `trainer.set_validator(metrics_validator())`.
Trainer::ValidateFn metrics_validator();
/// fitness of a report (the formula above).
double fitness(const eval::Metrics& m, double dist_weight, double d_max);

}  // namespace omnidist::engine
