#include "omnidist/engine/eval_options.hpp"

#include "omnidist/core/config_ranges.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/data/loader.hpp"

namespace omnidist::engine {

EvalOptions EvalOptions::from_config(const Config& cfg) {
  EvalOptions o;
  o.conf = cfg.get<double>("eval.conf");
  o.iou = cfg.get<double>("eval.iou");
  o.max_det = cfg.get<int>("eval.max_det");
  o.multi_label = cfg.get<bool>("eval.multi_label");
  o.match_iou = cfg.get<double>("eval.match_iou");
  o.distance_bins = cfg.get<std::vector<double>>("eval.distance_bins", {});
  o.shift_pp = cfg.get<double>("eval.shift_pp");
  o.group_by = cfg.get<std::string>("eval.group_by");
  o.distance = eval::parse_distance_source(cfg.get<std::string>("eval.distance"));
  o.interval_level = cfg.get<double>("eval.interval_level");
  o.interval_groups = cfg.get<std::string>("eval.interval_groups");
  const auto lo = data::LoaderOptions::from_config(cfg, /*train=*/false);
  o.batch = lo.batch;
  o.imgsz = lo.imgsz;
  o.workers = lo.workers;
  if (!o.group_by.empty() && o.group_by != "condition")
    throw ConfigError("eval.group_by", "can group by `condition` (the meta column) only, not '" + o.group_by + "'");
  if (o.interval_groups != "none" && o.interval_groups != "distance")
    throw ConfigError("eval.interval_groups", "must be none or distance, not '" + o.interval_groups + "'");
  return o;
}

void EvalOptions::check_ranges() const {
  check_range("eval.conf", conf);
  check_range("eval.iou", iou);
  check_range("eval.max_det", max_det);
  check_range("eval.match_iou", match_iou);
  check_range("eval.batch", batch);
}

eval::MetricsOptions metrics_options(const EvalOptions& o, const data::DatasetConfig& ds, double d_max) {
  eval::MetricsOptions m;
  m.names = ds.names;
  m.match_iou = o.match_iou;
  std::vector<double> bins = o.distance_bins;
  if (bins.empty()) {
    auto it = ds.info.find("preset");
    if (it != ds.info.end()) bins = eval::paper_distance_bins(it->second);
  }
  m.distance_bins = eval::resolve_distance_bins(bins, d_max);
  m.grouped = !o.group_by.empty();
  return m;
}

Json settings_json(const EvalOptions& o) {
  Json s = Json::object();
  s["conf"] = Json(o.conf);
  s["nms_iou"] = Json(o.iou);
  s["max_det"] = Json(o.max_det);
  s["multi_label"] = Json(o.multi_label);
  s["shift_pp"] = Json(o.shift_pp);
  s["group_by"] = Json(o.group_by);
  s["distance"] = Json(eval::to_string(o.distance));
  s["imgsz"] = Json(o.imgsz);
  s["batch"] = Json(o.batch);
  return s;
}

std::string group_of(const std::string& group_by, const std::string& condition) {
  return group_by.empty() ? std::string() : condition;
}

}  // namespace omnidist::engine
