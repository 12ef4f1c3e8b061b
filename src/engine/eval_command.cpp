#include "omnidist/engine/eval_command.hpp"

#include <spdlog/spdlog.h>

#include <filesystem>
#include <memory>
#include <set>

#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/engine/checkpoint_loading.hpp"
#include "omnidist/engine/device.hpp"
#include "omnidist/engine/distance_calibration.hpp"
#include "omnidist/engine/evaluate_predictions.hpp"
#include "omnidist/engine/evaluator.hpp"
#include "omnidist/eval/console_table.hpp"
#include "omnidist/engine/run_inputs.hpp"
#include "omnidist/engine/run_outputs.hpp"
#include "omnidist/eval/predictions.hpp"
#include "omnidist/eval/report.hpp"
#include "omnidist/model/int8_model.hpp"
#include "omnidist/model/device_precision.hpp"

namespace omnidist::engine {
namespace fs = std::filesystem;

namespace {

// The folder a checkpoint's evaluation goes to unless --out names one:
// eval_<split>_<estimator>[_shift<px>][_<precision>] beside the weights (the
// precision unless fp32), numbered 2, 3, ... as run folders when taken, so a
// second evaluation never replaces the first.
std::string default_out_for_weights(const std::string& weights, const std::string& split, const EvalOptions& eo,
                                    const std::string& precision) {
  std::string name = "eval_" + split + "_" + eval::to_string(eo.distance);
  if (eo.shift_pp != 0) name += "_shift" + std::to_string(static_cast<int>(eo.shift_pp));
  if (!precision.empty() && precision != "fp32") name += "_" + precision;
  return resolve_run_dir(fs::path(weights).parent_path().string(), name, /*exist_ok=*/false, /*resume=*/false);
}

// eval_<split> beside a predictions file, numbered when taken.
std::string default_out_for_predictions(const std::string& predictions, const std::string& split) {
  std::string name = "eval_" + split;
  return resolve_run_dir(fs::path(predictions).parent_path().string(), name, /*exist_ok=*/false, /*resume=*/false);
}

// An explicit --out that already holds an evaluation is replaced, and says so.
void note_replaced(const std::string& out) {
  if (fs::exists(fs::path(out) / "metrics.json"))
    spdlog::warn("eval: replacing the evaluation in {} (--out names it; leave --out out for a new numbered folder)",
                 out);
}

eval::MetricsReport score_predictions(const std::string& path, const data::Dataset& ds, const EvalOptions& eo,
                                      eval::DistanceEstimator* est) {
  std::set<std::string> stems;
  for (const auto& r : ds.refs()) stems.insert(r.stem);
  const auto preds = eval::read_predictions(path, stems, ds.config().nc());
  return evaluate_predictions(ds, preds, eo, est);
}

// The plots' titles name what was scored: the weights' run folder and file
// (with the estimator when it is not the learned head), or the predictions file.
std::string plot_title(const EvalRequest& r, eval::DistanceSource estimator) {
  if (!r.weights) return fs::path(*r.predictions).filename().string();
  const fs::path p(*r.weights);
  const std::string model = p.parent_path().filename().string() + "/" + p.filename().string();
  return estimator == eval::DistanceSource::kLearned ? model
                                                     : eval::to_string(estimator) + " distance, boxes of " + model;
}

}  // namespace

EvalOutcome run_eval(const EvalRequest& r) {
  const auto& weights = r.weights;
  if (weights.has_value() == r.predictions.has_value())
    throw Error("eval: give exactly one of --weights CKPT or --predictions P.jsonl");
  // A typo in --data or --split is reported before the model loads.
  if (!r.data.empty()) {
    const data::DatasetConfig dc = data::read_dataset_config(r.data);
    if (!r.split.empty()) dc.split_path(r.split);
  }
  LoadedModel lm;
  Config cfg;
  if (weights) {
    if (!r.config.empty()) throw Error("eval: --config is for --predictions; a checkpoint carries its config");
    lm = load_model_checkpoint(*weights, device_from_overrides(r.overrides), r.fuse, r.overrides);
    cfg = lm.cfg;
  } else {
    cfg = r.config.empty() ? Config::defaults(r.overrides) : Config::load(r.config, r.overrides);
  }
  apply_runtime(cfg);
  const RunInputs in = RunInputs::from_config(cfg, r.data);
  const std::string& data_path = in.dataset;
  const std::string split = !r.split.empty() ? r.split : weights ? in.val_split : "val";
  auto ds = in.open_split(split, "eval");

  EvalOptions eo = EvalOptions::from_config(cfg);
  const double d_max = ds.config().d_max > 0 ? ds.config().d_max : lm.d_max;
  std::unique_ptr<eval::DistanceEstimator> est;
  if (eo.distance != eval::DistanceSource::kLearned)
    est = eval::make_distance_estimator(eo.distance, in.estimator_inputs(cfg, ds, d_max));

  EvalOutcome outcome;
  Json settings = settings_json(eo);
  settings["data"] = Json(data_path);
  settings["split"] = Json(split);
  std::string out = r.out;
  if (weights) {
    settings["weights"] = Json(*weights);
    settings["fused"] = Json(r.fuse);
    settings["precision"] = Json(model::inference_precision_name(*lm.model));
    if (out.empty()) out = default_out_for_weights(*weights, split, eo, model::inference_precision_name(*lm.model));
    Evaluator ev(lm.model, eo, in.torch_device());
    outcome.report = ev.run(ds, est.get());
    if (eo.distance == eval::DistanceSource::kLearned)
      if (auto cal = checkpoint_calibration(lm, *weights)) add_interval_metrics(outcome.report, *cal, eo.interval_level);
  } else {
    settings["predictions"] = Json(*r.predictions);
    if (out.empty()) out = default_out_for_predictions(*r.predictions, split);
    outcome.report = score_predictions(*r.predictions, ds, eo, est.get());
  }
  if (outcome.report.overall.n_images == 0)
    throw InputError(data_path, 0, "eval: no image of split '" + split + "' could be read (" +
                                       std::to_string(ds.size()) + " listed; see the warnings above): nothing to score");
  settings["threads"] = Json(static_cast<int64_t>(at::get_num_threads()));  // what the run used
  if (!r.out.empty()) note_replaced(out);
  outcome.metrics_path = eval::write_report(out, outcome.report, settings, /*plots=*/false);
  eval::write_report_plots(out, outcome.report, plot_title(r, eo.distance));
  return outcome;
}

std::string eval_tables(const eval::MetricsReport& r) {
  std::string s = eval::summary_table(r.overall, r.groups) + "\n\n" + eval::class_table(r.overall) + "\n";
  if (!r.overall.per_bin.empty()) s += "\n" + eval::bin_table(r.overall) + "\n";
  if (r.intervals) s += "\n" + interval_table(*r.intervals);
  return s;
}

}  // namespace omnidist::engine
