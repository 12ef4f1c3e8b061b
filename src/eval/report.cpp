#include "omnidist/eval/report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "omnidist/core/machine.hpp"
#include "omnidist/core/atomic_file.hpp"

namespace omnidist::eval {

namespace {

Json num(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

Json errors_json(const DistanceErrors& e) {
  Json o = Json::object();
  o["abs_err"] = num(e.abs_err);
  o["w_err"] = num(e.w_err);
  o["cw_abs_err"] = num(e.cw_abs_err);
  o["n_matched"] = Json(static_cast<int64_t>(e.n_matched));
  o["n_relative"] = Json(static_cast<int64_t>(e.n_relative));
  o["n_gt_distance"] = Json(static_cast<int64_t>(e.n_gt));
  o["mean_d"] = num(e.mean_d);
  o["mean_d_hat"] = num(e.mean_d_hat);
  return o;
}

void merge(Json& into, const Json& from) {
  for (const auto& [k, v] : from.items()) into[k] = v;
}

std::string num_text(double v, int prec = 6) { return std::isfinite(v) ? fmt::format("{:.{}g}", v, prec) : ""; }

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

}  // namespace

Json to_json(const Metrics& m) {
  Json o = Json::object();
  o["precision"] = num(m.precision);
  o["recall"] = num(m.recall);
  o["map50"] = num(m.map50);
  o["map50_95"] = num(m.map50_95);
  o["best_conf"] = num(m.best_conf);
  o["n_images"] = Json(static_cast<int64_t>(m.n_images));
  o["n_gt"] = Json(static_cast<int64_t>(m.n_gt));
  o["n_pred"] = Json(static_cast<int64_t>(m.n_pred));
  merge(o, errors_json(m.distance));
  Json classes = Json::array();
  for (const auto& c : m.per_class) {
    Json co = Json::object();
    co["class"] = Json(c.cls);
    co["name"] = Json(c.name);
    co["n_gt"] = Json(static_cast<int64_t>(c.n_gt));
    co["n_pred"] = Json(static_cast<int64_t>(c.n_pred));
    co["n_images"] = Json(static_cast<int64_t>(c.n_images));
    co["scored"] = Json(c.scored);
    co["precision"] = num(c.precision);
    co["recall"] = num(c.recall);
    co["map50"] = num(c.map50);
    co["map50_95"] = num(c.map50_95);
    merge(co, errors_json(c.distance));
    classes.push_back(co);
  }
  Json bins = Json::array();
  for (const auto& b : m.per_bin) {
    Json bo = Json::object();
    bo["lo"] = num(b.lo);
    bo["hi"] = num(b.hi);
    bo["bin"] = Json(b.label);
    merge(bo, errors_json(b.distance));
    bins.push_back(bo);
  }
  Json out = Json::object();
  out["overall"] = o;
  out["per_class"] = classes;
  out["per_bin"] = bins;
  return out;
}

Json to_json(const MetricsReport& r, const Json& settings) {
  Json root = to_json(r.overall);
  Json s = settings.is_object() ? settings : Json::object();
  Json thr = Json::array(), edges = Json::array(), names = Json::array();
  for (double t : r.options.iou_thresholds) thr.push_back(num(t));
  for (double e : r.options.distance_bins) edges.push_back(num(e));
  for (const auto& n : r.options.names) names.push_back(Json(n));
  s["iou_thresholds"] = thr;
  s["match_iou"] = num(r.options.match_iou);
  s["distance_bins"] = edges;
  s["names"] = names;
  // Figures depend on the CPU (docs/performance.md): every metrics.json names it.
  if (!s.contains("cpu")) s["cpu"] = Json(cpu_model_name());
  if (!s.contains("isa")) s["isa"] = Json(cpu_isa());
  root["settings"] = s;
  Json groups = Json::object();
  for (const auto& [k, m] : r.groups) groups[k] = to_json(m);
  root["per_group"] = groups;
  if (r.intervals) root["distance_interval"] = interval_metrics_json(*r.intervals);
  return root;
}

std::string per_image_csv(const MetricsReport& r) {
  std::ostringstream os;
  // The scale column (the head's b, normalised units) only for a model that predicts it.
  const bool scale = std::any_of(r.pairs.begin(), r.pairs.end(), [](const MatchedPair& p) { return p.scale > 0; });
  os << "image,group,class,name,score,iou,d,d_hat" << (scale ? ",scale" : "") << "\n";
  for (const auto& p : r.pairs) {
    const std::string name = p.cls < static_cast<int>(r.options.names.size()) ? r.options.names[p.cls] : "";
    os << csv_field(p.image) << "," << csv_field(p.group) << "," << p.cls << "," << csv_field(name) << ","
       << num_text(p.score) << "," << num_text(p.iou) << "," << (p.d >= 0 ? num_text(p.d, 8) : "") << ","
       << (p.d_hat >= 0 ? num_text(p.d_hat, 8) : "");
    if (scale) os << "," << (p.scale > 0 ? num_text(p.scale, 8) : "");
    os << "\n";
  }
  return os.str();
}

std::string write_report(const std::string& dir, const MetricsReport& r, const Json& settings, bool plots) {
  make_dirs(dir);
  const std::string path = dir + "/metrics.json";
  write_json_file(path, to_json(r, settings));
  write_file_atomic(dir + "/per_image.csv", per_image_csv(r));
  if (plots) {
    std::string model;  // titles name what was scored: the weights' run folder, or the predictions file
    if (const Json* w = json_find(settings, "weights"); w && w->is_string()) {
      const auto p = std::filesystem::path(w->get<std::string>());
      model = p.parent_path().filename().string() + "/" + p.filename().string();
    } else if (const Json* q = json_find(settings, "predictions"); q && q->is_string()) {
      model = std::filesystem::path(q->get<std::string>()).filename().string();
    }
    write_report_plots(dir, r, model);
  }
  return path;
}

}  // namespace omnidist::eval
