// `omnidist eval`; `omnidist eval --help` lists the flags declared below, then kMore.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <filesystem>
#include <set>

#include "cli.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/engine/evaluator.hpp"
#include "omnidist/eval/console_table.hpp"
#include "omnidist/eval/predictions.hpp"
#include "omnidist/eval/report.hpp"
#include "omnidist/model/device_precision.hpp"

namespace {

using namespace omnidist;
namespace fs = std::filesystem;

void print_summary(const eval::MetricsReport& r) {
  const auto& m = r.overall;
  std::printf("%-12s %8s %8s %8s %10s %9s %9s %9s %8s\n", "", "P", "R", "mAP@.5", "mAP@.5:.95", "Abs.Err", "W.Err",
              "CW.Abs", "matched");
  auto row = [](const std::string& name, const eval::Metrics& m) {
    std::printf("%-12s %8.4f %8.4f %8.4f %10.4f %9.3f %9.4f %9.3f %8ld\n", name.c_str(), m.precision, m.recall,
                m.map50, m.map50_95, m.distance.abs_err, m.distance.w_err, m.distance.cw_abs_err,
                m.distance.n_matched);
  };
  row("all", m);
  for (const auto& [g, gm] : r.groups) row(g, gm);
  std::printf("\n%s\n", eval::class_table(m).c_str());
  if (!m.per_bin.empty()) {
    std::printf("\n%-12s %9s %9s %9s %8s %8s\n", "bin (m)", "Abs.Err", "W.Err", "CW.Abs", "matched", "gt");
    for (const auto& b : m.per_bin)
      std::printf("%-12s %9.3f %9.4f %9.3f %8ld %8ld\n", b.label.c_str(), b.distance.abs_err, b.distance.w_err,
                  b.distance.cw_abs_err, b.distance.n_matched, b.distance.n_gt);
  }
}

int run_eval(cli::Args& a) {
  std::optional<std::string> weights, preds_path, distance, group_by, precision;
  std::optional<double> shift;
  std::string data_flag, split_flag, out_flag, cfg_path;
  bool no_fuse = false;
  a.option("--weights", weights, "checkpoint to score (its config, with key=value overrides)");
  a.option("--predictions", preds_path, "P.jsonl to score instead (docs/metrics.md)");
  a.option("--data", data_flag, "DATASET.yaml (default: the config's data.dataset)");
  a.option("--split", split_flag, "split to score (default: data.val_split; val for --predictions)");
  a.option("--out", out_flag, "output folder (default: next to the weights or the predictions)");
  a.option("--config", cfg_path, "EXP.yaml for --predictions (a checkpoint carries its config)");
  a.option("--distance", distance, "learned | geometric | depth-model (sets eval.distance)");
  a.option("--shift-pp", shift, "shift the calibration's principal point by PX (sets eval.shift_pp)");
  a.option("--group-by", group_by, "condition: rows per meta/<split>.csv condition (sets eval.group_by)");
  a.flag("--no-fuse", no_fuse, "keep Conv+BN unfused");
  a.option("--precision", precision, "auto | fp32 | bf16 | fp16 (sets precision)");
  a.operands();
  a.parse();
  if (weights.has_value() == preds_path.has_value())
    throw Error("eval: give exactly one of --weights CKPT or --predictions P.jsonl");

  std::vector<std::string> overrides = a.overrides();
  if (distance) overrides.push_back("eval.distance=" + *distance);
  if (shift) overrides.push_back(fmt::format("eval.shift_pp={}", *shift));
  if (group_by) overrides.push_back("eval.group_by=" + *group_by);
  if (precision) overrides.push_back("precision=" + *precision);

  engine::LoadedModel lm;
  Config cfg;
  if (weights) {
    if (!cfg_path.empty()) throw Error("eval: --config is for --predictions; a checkpoint carries its config");
    const Config peek = Config::defaults(overrides);
    lm = engine::load_model_checkpoint(*weights, engine::device_from_string(peek.get<std::string>("device")), !no_fuse,
                                       overrides);
    cfg = lm.cfg;
  } else {
    cfg = cfg_path.empty() ? Config::defaults(overrides) : Config::load(cfg_path, overrides);
  }
  apply_runtime(cfg);
  const std::string data_path = data_flag.empty() ? cfg.get<std::string>("data.dataset") : data_flag;
  if (data_path.empty()) throw Error("eval: --data DATASET.yaml is required");
  const std::string split = !split_flag.empty() ? split_flag : weights ? cfg.get<std::string>("data.val_split") : "val";
  auto ds = data::Dataset::open(data_path, split);
  if (int n = cfg.get<int>("data.max_images"); n > 0) ds.truncate(n);

  engine::EvalOptions eo = engine::EvalOptions::from_config(cfg);
  const double d_max = ds.config().d_max > 0 ? ds.config().d_max : lm.d_max;
  std::unique_ptr<eval::DistanceEstimator> est;
  const bool keep_own = eo.distance == "learned";
  if (!keep_own) est = eval::make_distance_estimator(eo.distance, cfg, ds, d_max);

  eval::MetricsReport report;
  Json settings = engine::settings_json(eo);
  settings["data"] = Json(data_path);
  settings["split"] = Json(split);
  std::string out = out_flag;
  if (weights) {
    settings["weights"] = Json(*weights);
    settings["fused"] = Json(!no_fuse);
    settings["precision"] = Json(std::string(c10::toString(model::compute_dtype(*lm.model))));
    if (out.empty()) {
      out = (fs::path(*weights).parent_path() / ("eval_" + split + "_" + eo.distance)).string();
      if (eo.shift_pp != 0) out += "_shift" + std::to_string(static_cast<int>(eo.shift_pp));
    }
    engine::Evaluator ev(lm.model, eo, engine::device_from_string(cfg.get<std::string>("device")));
    report = ev.run(ds, est.get());
  } else {
    std::set<std::string> stems;
    for (const auto& r : ds.refs()) stems.insert(r.stem);
    const auto preds = eval::read_predictions(*preds_path, stems, ds.config().nc());
    settings["predictions"] = Json(*preds_path);
    if (out.empty()) out = (fs::path(*preds_path).parent_path() / ("eval_" + split)).string();
    report = engine::evaluate_predictions(ds, preds, eo, est.get());
  }
  settings["threads"] = Json(static_cast<int64_t>(at::get_num_threads()));  // what the run used
  const std::string path = eval::write_report(out, report, settings, true);
  print_summary(report);
  spdlog::info("wrote {} (+ per_image.csv and plots)", path);
  return 0;
}

const char* const kMore = R"(
omnidist eval --weights CKPT ...             score a checkpoint
omnidist eval --predictions P.jsonl --data DATASET.yaml ...   score a predictions file
omnidist val ...   the same command under the name YOLO users know
Any config key can be set as key=value too, e.g. eval.conf=0.25 eval.iou=0.6.
Prints the overall, per-group, per-bin and per-class rows; writes metrics.json,
per_image.csv and the plots (PR, P/R/F1-confidence, confusion matrix, distance
scatter / error histogram / bins) to --out (default: next to the weights).
)";
}  // namespace

OD_COMMAND(eval, "score a checkpoint (--weights) or a predictions file (--predictions) on a dataset split", kMore, run_eval);
OD_COMMAND(val, "alias of eval (as in YOLOv5/v8)", kMore, run_eval);
