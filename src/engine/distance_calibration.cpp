#include "omnidist/engine/distance_calibration.hpp"

#include <spdlog/spdlog.h>

#include <filesystem>

#include "omnidist/core/error.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/loader.hpp"
#include "omnidist/engine/device.hpp"
#include "omnidist/engine/evaluator.hpp"
#include "omnidist/engine/hooks.hpp"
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
  eo.distance = "learned";
  Evaluator ev(model, eo, device);
  return calibrate_report(ev.run(val, nullptr), model::to_string(model->options().distance_head().uncertainty()),
                          distance_coding(model->options()), eo);
}

void store_calibration(const std::string& path, const eval::IntervalCalibration& cal) {
  model::Checkpoint c = model::load_checkpoint(path);
  c.strings[model::kDistanceCalibrationKey] = dump_json(cal.to_json());
  model::save_checkpoint(path, c);
}

void add_interval_metrics(eval::MetricsReport& r, const eval::IntervalCalibration& cal, double level) {
  r.intervals = eval::interval_metrics(r.pairs, cal, r.options.distance_bins, level);
}

eval::IntervalCalibration calibrate_checkpoint(const std::string& weights, const std::string& data,
                                               const std::string& split, const std::vector<std::string>& overrides) {
  const LoadedModel lm = load_model_checkpoint(weights, device_from_overrides(overrides), /*fuse=*/true, overrides);
  if (!lm.model->layout().has(model::Extra::kDistanceScale))
    throw InputError(weights, 0, "calibrate: the model predicts no distance scale (trained with model.distance_uncertainty: none)");
  Config cfg = lm.cfg;
  apply_runtime(cfg);
  const std::string data_path = data.empty() ? cfg.get<std::string>("data.dataset") : data;
  if (data_path.empty()) throw Error("calibrate: --data DATASET.yaml is required");
  auto ds = data::Dataset::open(data_path, split.empty() ? cfg.get<std::string>("data.val_split") : split);
  if (int n = cfg.get<int>("data.max_images"); n > 0) ds.truncate(n);
  const EvalOptions eo = EvalOptions::from_config(cfg);
  data::LoaderOptions lo;
  lo.imgsz = eo.imgsz;
  lo.stride = static_cast<int>(lm.model->strides().back());
  lo.batch = eo.batch;
  lo.workers = eo.workers;
  lo.shuffle = false;
  lo.augment = data::TransformOptions::none();
  data::Loader loader(ds, lo);
  const auto cal = calibrate_model(lm.model, loader, eo, device_from_string(cfg.get<std::string>("device")));
  store_calibration(weights, cal);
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
    EvalOptions eo = EvalOptions::from_config(t.config());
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
    spdlog::info("distance intervals: {} calibration pairs, {:.0f}% score quantile {:.3f} (x b), constant-width b {:.5f}",
                 cal.n, 100 * eo.interval_level, cal.quantile(eo.interval_level), cal.constant_scale);
    if (cal.grouped()) spdlog::info("distance intervals per predicted-distance bin: {}", group_summary(cal, eo.interval_level));
  }
};

}  // namespace

std::shared_ptr<HookBase> make_calibration_hook() { return std::make_shared<CalibrationHook>(); }

}  // namespace omnidist::engine
