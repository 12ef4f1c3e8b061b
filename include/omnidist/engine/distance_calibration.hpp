#pragma once
// Calibrated distance intervals for a model with a distance-scale head
// (model.distance_uncertainty): split-conformal calibration on the validation
// split, stored in the checkpoint (`distance_calibration`), read back for
// eval, detect, track and export (docs/metrics.md "Distance intervals").
//
//   auto cal = calibrate_model(lm.model, val_loader, EvalOptions::from_config(cfg), device);
//   store_calibration("runs/y7-d-u/best.ckpt", cal);
//   if (auto c = checkpoint_calibration(lm, "best.ckpt")) add_interval_metrics(report, *c, 0.9);
#include <c10/core/Device.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "omnidist/engine/checkpoint_loading.hpp"
#include "omnidist/engine/eval_options.hpp"
#include "omnidist/eval/distance_interval.hpp"
#include "omnidist/eval/metrics.hpp"

namespace omnidist::data {
class Loader;
}

namespace omnidist::engine {

class HookBase;

/// The model's distance normalisation, as the intervals use it.
eval::DistanceCoding distance_coding(const model::YoloOptions& o);

/// The calibration a checkpoint carries; nullopt when it has none or its model
/// predicts no scale. InputError naming `source` when it is malformed.
std::optional<eval::IntervalCalibration> checkpoint_calibration(const LoadedModel& lm, const std::string& source);

/// Calibrates intervals of `family` on the matched pairs of `r`; with
/// eo.interval_groups "distance" also per bin of r's distance bins (by the
/// predicted distance). omnidist::Error when no pair carries a scale.
eval::IntervalCalibration calibrate_report(const eval::MetricsReport& r, const std::string& family,
                                           const eval::DistanceCoding& coding, const EvalOptions& eo);

/// Evaluates `model` on `val` (learned distances) and calibrates its intervals on
/// the matched pairs (calibrate_report). omnidist::Error when the model predicts no scale.
eval::IntervalCalibration calibrate_model(const model::Yolo& model, data::Loader& val, EvalOptions eo,
                                          c10::Device device);

/// Writes `cal` into the checkpoint at `path` (atomically; the rest unchanged).
void store_calibration(const std::string& path, const eval::IntervalCalibration& cal);

/// Logs the calibration (pairs, score quantiles at 50/80/90/95 %), and warns
/// when it has too few pairs for `level` (eval.interval_level): the outputs
/// then say "uncalibrated".
void log_calibration(const eval::IntervalCalibration& cal, double level, const std::string& source);

/// Scores `cal`'s intervals on `r`'s pairs into r.intervals (bins: r's).
void add_interval_metrics(eval::MetricsReport& r, const eval::IntervalCalibration& cal, double level);

/// The terminal's table of r.intervals: coverage, mean width and interval
/// score at each level (0.5, 0.8, 0.9, 0.95 and eval.interval_level), beside
/// the constant-width baseline's; "uncalibrated" where the calibration has
/// too few pairs for the level.
std::string interval_table(const eval::IntervalMetrics& m);

/// `omnidist calibrate`: calibrates the checkpoint at `weights` on `split` of
/// `data` ("" = its own dataset and data.val_split) and stores the result in it.
eval::IntervalCalibration calibrate_checkpoint(const std::string& weights, const std::string& data,
                                               const std::string& split, const std::vector<std::string>& overrides);

/// After training (main process): calibrates best.ckpt (else last.ckpt) on the
/// validation split, stores the result in both and in distance_calibration.json.
std::shared_ptr<HookBase> make_calibration_hook();

}  // namespace omnidist::engine
