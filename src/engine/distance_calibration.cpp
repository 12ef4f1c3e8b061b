#include "omnidist/engine/distance_calibration.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <filesystem>

#include "omnidist/core/error.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/loader.hpp"
#include "omnidist/engine/device.hpp"
#include "omnidist/engine/evaluator.hpp"
#include "omnidist/engine/hooks.hpp"
#include "omnidist/engine/run_checkpoint.hpp"
#include "omnidist/engine/run_inputs.hpp"
#include "omnidist/engine/trainer.hpp"
#include "omnidist/model/checkpoint.hpp"

namespace omnidist::engine {
namespace fs = std::filesystem;

eval::DistanceCoding distance_coding(const model::YoloOptions& o) {
  return {o.distance_head().d_max(), o.distance_head().norm() == model::DistanceNorm::kLog};
}

std::optional<eval::IntervalCalibration> checkpoint_calibration(const LoadedModel& lm, const std::string& source) {
  if (lm.distance_calibration.empty() || !lm.model->layout().has(model::Extra::kDistanceScale)) return std::nullopt;
  return eval::IntervalCalibration::from_json(parse_json(lm.distance_calibration, source), source);
}

eval::IntervalCalibration calibrate_report(const eval::MetricsReport& r, const std::string& family,
                                           const eval::DistanceCoding& coding, const EvalOptions& eo) {
  // Mondrian groups: the bins the distance errors are reported in, on the predicted distance.
  const std::vector<double> groups = eo.interval_groups == "distance" ? r.options.distance_bins : std::vector<double>{};
  return eval::calibrate_intervals(r.pairs, family, coding, groups);
}

eval::IntervalCalibration calibrate_model(const model::Yolo& model, data::Loader& val, EvalOptions eo,
                                          c10::Device device) {
  OD_CHECK(model->layout().has(model::Extra::kDistanceScale),
           "calibrate: the model predicts no distance scale (model.distance_uncertainty: none)");
  eo.shift_pp = 0;
  eo.distance = eval::DistanceSource::kLearned;
  Evaluator ev(model, eo, device);
  return calibrate_report(ev.run(val, nullptr), model::to_string(model->options().distance_head().uncertainty()),
                          distance_coding(model->options()), eo);
}

void store_calibration(const std::string& path, const eval::IntervalCalibration& cal) {
  remove_dead_temp_copies(path);  // a kill during an earlier rewrite left its temporary copy
  model::Checkpoint c = model::load_checkpoint(path);
  c.strings[model::kDistanceCalibrationKey] = dump_json(cal.to_json());
  model::save_checkpoint(path, c);
}

void log_calibration(const eval::IntervalCalibration& cal, double level, const std::string& source) {
  auto q = [&](double l) {
    return cal.calibrated_at(l) ? fmt::format("{:g}% {:.3f}", 100 * l, cal.quantile(l))
                                : fmt::format("{:g}% uncalibrated", 100 * l);
  };
  spdlog::info("{}: distance intervals calibrated on {} pairs; score quantiles {}, {}, {}, {} (x b), constant-width b "
               "{:.5f}", source, cal.n, q(0.5), q(0.8), q(0.9), q(0.95), cal.constant_scale);
  if (!cal.calibrated_at(level))
    spdlog::warn("{}: {}: eval, detect, track and ONNX files report the {:g}% intervals as uncalibrated; calibrate "
                 "on a larger split (omnidist calibrate --weights {} --split ...) or lower eval.interval_level",
                 source, cal.uncalibrated_reason(level), 100 * level, source);
  else if (cal.grouped())
    spdlog::info("distance intervals per predicted-distance bin at {:g}%: {}", 100 * level, group_summary(cal, level));
}

void add_interval_metrics(eval::MetricsReport& r, const eval::IntervalCalibration& cal, double level) {
  if (!cal.calibrated_at(level))
    spdlog::warn("distance intervals uncalibrated at {:g}%: {}; metrics.json says \"calibrated\": false there",
                 100 * level, cal.uncalibrated_reason(level));
  r.intervals = eval::interval_metrics(r.pairs, cal, r.options.distance_bins, level);
}

std::string interval_table(const eval::IntervalMetrics& m) {
  std::string out = fmt::format("distance intervals ({} matched objects with a scale; NLL {:.3f}, constant width {:.3f})\n",
                                m.n, m.nll, m.nll_constant);
  out += fmt::format("{:>7} {:>9} {:>9} {:>9} {:>11} {:>11}\n", "level", "coverage", "width m", "IS m", "const cov",
                     "const width");
  for (const auto& s : m.at_levels) {
    if (!s.calibrated) {
      out += fmt::format("{:>6g}% {:>9}\n", 100 * s.level, "uncalibrated (too few calibration pairs)");
      continue;
    }
    out += fmt::format("{:>6g}% {:>9.3f} {:>9.3f} {:>9.3f} {:>11.3f} {:>11.3f}\n", 100 * s.level, s.coverage, s.width,
                       s.interval_score, s.constant_coverage, s.constant_width);
  }
  return out;
}

eval::IntervalCalibration calibrate_checkpoint(const std::string& weights, const std::string& data,
                                               const std::string& split, const std::vector<std::string>& overrides) {
  const LoadedModel lm = load_model_checkpoint(weights, device_from_overrides(overrides), /*fuse=*/true, overrides);
  if (!lm.model->layout().has(model::Extra::kDistanceScale))
    throw InputError(weights, 0, "calibrate: the model predicts no distance scale (trained with model.distance_uncertainty: none)");
  Config cfg = lm.cfg;
  apply_runtime(cfg);
  const RunInputs in = RunInputs::from_config(cfg, data);
  auto ds = in.open_split(split.empty() ? in.val_split : split, "calibrate");
  const EvalOptions eo = EvalOptions::from_config(cfg);
  data::Loader loader(ds, eval_loader_options(eo, static_cast<int>(lm.model->strides().back())));
  const auto cal = calibrate_model(lm.model, loader, eo, in.torch_device());
  store_calibration(weights, cal);
  log_calibration(cal, eo.interval_level, weights);
  return cal;
}

namespace {

class CalibrationHook : public HookBase {
 public:
  void after_train(Trainer& t) override {
    if (!t.is_main() || t.run().dir.empty() || !t.loaders().val) return;
    if (!t.modules().model->layout().has(model::Extra::kDistanceScale)) return;
    const std::string best = t.run().dir + "/best.ckpt", last = t.run().dir + "/last.ckpt";
    const std::string source = fs::exists(best) ? best : last;
    if (!fs::exists(source)) return;
    spdlog::info("calibrating the distance intervals of {} on the {} split", source, t.loaders().val->dataset().split());
    const LoadedModel lm = load_model_checkpoint(source, t.run().device, /*fuse=*/true);
    const EvalOptions& eo = t.settings().eval;
    eval::IntervalCalibration cal;
    try {
      cal = calibrate_model(lm.model, *t.loaders().val, eo, t.run().device);
    } catch (const Error& e) {  // e.g. a run too short to match any object: the weights stay usable
      spdlog::warn("distance intervals not calibrated: {}; run `omnidist calibrate --weights {}` later", e.what(), source);
      return;
    }
    for (const auto& p : {best, last})
      if (fs::exists(p)) store_calibration(p, cal);
    write_json_file(t.run().dir + "/distance_calibration.json", cal.to_json());
    log_calibration(cal, eo.interval_level, source);
  }
};

}  // namespace

std::shared_ptr<HookBase> make_calibration_hook() { return std::make_shared<CalibrationHook>(); }

}  // namespace omnidist::engine
