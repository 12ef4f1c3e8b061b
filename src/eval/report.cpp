#include "omnidist/eval/report.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "omnidist/core/atomic_file.hpp"

namespace omnidist::eval {

using data::Json;

namespace {

Json num(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

Json errors_json(const DistanceErrors& e) {
  Json::Object o;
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

void merge(Json::Object& into, const Json& from) {
  for (const auto& [k, v] : from.as_object()) into[k] = v;
}

void pretty(const Json& j, int indent, int depth, std::string& out) {
  const std::string pad(static_cast<size_t>(indent * (depth + 1)), ' ');
  const std::string pad_end(static_cast<size_t>(indent * depth), ' ');
  if (j.is_array()) {
    const auto& a = j.as_array();
    // Arrays of scalars stay on one line (bin edges, thresholds).
    bool flat = true;
    for (const auto& e : a) flat = flat && !e.is_array() && !e.is_object();
    if (a.empty() || flat) {
      out += j.dump();
      return;
    }
    out += "[\n";
    for (size_t i = 0; i < a.size(); ++i) {
      out += pad;
      pretty(a[i], indent, depth + 1, out);
      out += i + 1 < a.size() ? ",\n" : "\n";
    }
    out += pad_end + "]";
  } else if (j.is_object()) {
    const auto& o = j.as_object();
    if (o.empty()) {
      out += "{}";
      return;
    }
    out += "{\n";
    size_t i = 0;
    for (const auto& [k, v] : o) {
      out += pad + Json(k).dump() + ": ";
      pretty(v, indent, depth + 1, out);
      out += ++i < o.size() ? ",\n" : "\n";
    }
    out += pad_end + "}";
  } else {
    out += j.dump();
  }
}

std::string fmt(double v, int prec = 6) {
  if (!std::isfinite(v)) return "";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", prec, v);
  return buf;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

}  // namespace

Json to_json(const Metrics& m) {
  Json::Object o;
  o["precision"] = num(m.precision);
  o["recall"] = num(m.recall);
  o["map50"] = num(m.map50);
  o["map50_95"] = num(m.map50_95);
  o["best_conf"] = num(m.best_conf);
  o["n_images"] = Json(static_cast<int64_t>(m.n_images));
  o["n_gt"] = Json(static_cast<int64_t>(m.n_gt));
  o["n_pred"] = Json(static_cast<int64_t>(m.n_pred));
  merge(o, errors_json(m.distance));
  Json::Array classes;
  for (const auto& c : m.per_class) {
    Json::Object co;
    co["class"] = Json(c.cls);
    co["name"] = Json(c.name);
    co["n_gt"] = Json(static_cast<int64_t>(c.n_gt));
    co["n_pred"] = Json(static_cast<int64_t>(c.n_pred));
    co["scored"] = Json(c.scored);
    co["precision"] = num(c.precision);
    co["recall"] = num(c.recall);
    co["map50"] = num(c.map50);
    co["map50_95"] = num(c.map50_95);
    merge(co, errors_json(c.distance));
    classes.push_back(co);
  }
  Json::Array bins;
  for (const auto& b : m.per_bin) {
    Json::Object bo;
    bo["lo"] = num(b.lo);
    bo["hi"] = num(b.hi);
    bo["bin"] = Json(b.label);
    merge(bo, errors_json(b.distance));
    bins.push_back(bo);
  }
  Json::Object out;
  out["overall"] = o;
  out["per_class"] = classes;
  out["per_bin"] = bins;
  return out;
}

Json to_json(const MetricsReport& r, const Json& settings) {
  Json root = to_json(r.overall);
  Json::Object s = settings.is_object() ? settings.as_object() : Json::Object{};
  Json::Array thr, edges, names;
  for (double t : r.options.iou_thresholds) thr.push_back(num(t));
  for (double e : r.options.distance_bins) edges.push_back(num(e));
  for (const auto& n : r.options.names) names.push_back(Json(n));
  s["iou_thresholds"] = thr;
  s["match_iou"] = num(r.options.match_iou);
  s["distance_bins"] = edges;
  s["names"] = names;
  root["settings"] = s;
  Json::Object groups;
  for (const auto& [k, m] : r.groups) groups[k] = to_json(m);
  root["per_group"] = groups;
  return root;
}

std::string pretty_json(const Json& j, int indent) {
  std::string out;
  pretty(j, indent, 0, out);
  out += "\n";
  return out;
}

std::string per_image_csv(const MetricsReport& r) {
  std::ostringstream os;
  os << "image,group,class,name,score,iou,d,d_hat\n";
  for (const auto& p : r.pairs) {
    const std::string name = p.cls < static_cast<int>(r.options.names.size()) ? r.options.names[p.cls] : "";
    os << csv_field(p.image) << "," << csv_field(p.group) << "," << p.cls << "," << csv_field(name) << ","
       << fmt(p.score) << "," << fmt(p.iou) << "," << (p.d >= 0 ? fmt(p.d, 8) : "") << ","
       << (p.d_hat >= 0 ? fmt(p.d_hat, 8) : "") << "\n";
  }
  return os.str();
}

std::string write_report(const std::string& dir, const MetricsReport& r, const Json& settings, bool plots) {
  make_dirs(dir);
  const std::string path = dir + "/metrics.json";
  write_file_atomic(path, pretty_json(to_json(r, settings)));
  write_file_atomic(dir + "/per_image.csv", per_image_csv(r));
  if (plots) {
    std::string model;  // titles name what was scored: the weights' run folder, or the predictions file
    if (const data::Json* w = settings.find("weights"); w && w->is_string()) {
      const auto p = std::filesystem::path(w->as_string());
      model = p.parent_path().filename().string() + "/" + p.filename().string();
    } else if (const data::Json* q = settings.find("predictions"); q && q->is_string()) {
      model = std::filesystem::path(q->as_string()).filename().string();
    }
    write_report_plots(dir, r, model);
  }
  return path;
}

}  // namespace omnidist::eval
