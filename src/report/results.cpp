#include "omnidist/report/results.hpp"

#include <algorithm>
#include <fmt/format.h>

#include <cmath>
#include <filesystem>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"

namespace omnidist::report {

namespace fs = std::filesystem;

const MetricsFile* ModelResult::at_shift(double px) const {
  for (const auto& [s, f] : shifts)
    if (std::abs(s - px) < 1e-9) return &f;
  return nullptr;
}

double metric(const Json& j, const std::vector<std::string>& path) {
  const Json* cur = &j;
  for (const auto& k : path) {
    cur = json_find(*cur, k);
    if (!cur) return NAN;
  }
  return cur->is_number() ? cur->get<double>() : NAN;
}

std::string shift_key(double px) { return fmt::format("{:g}", px); }

namespace {

std::string str(const Json& j, const std::string& key, const std::string& fallback = "") {
  const Json* v = json_find(j, key);
  return v && v->is_string() ? v->get<std::string>() : fallback;
}

// The values the tables read as numbers must be numbers (or null, how a NaN
// is written): a string or a list there would print as "–" and hide a
// damaged or hand-edited file.
void require_numbers(const Json& j, const std::vector<const char*>& keys, const std::string& where,
                     const std::string& file) {
  if (!j.is_object()) return;
  for (const char* k : keys)
    if (const Json* v = json_find(j, k); v && !v->is_number() && !v->is_null())
      throw InputError(file, 0, "'" + where + k + "' must be a number, got " + v->dump());
}

void check_metric_types(const Json& j, const std::string& where, const std::string& file) {
  if (!j.is_object()) return;
  static const std::vector<const char*> kScores = {
      "w_err", "abs_err", "precision", "recall", "map50", "map50_95", "n_matched"};
  for (const auto& [k, v] : j.items()) {
    if (k == "overall") require_numbers(v, kScores, where + "overall.", file);
    if (k == "per_bin" && v.is_array())
      for (std::size_t i = 0; i < v.size(); ++i)
        require_numbers(v[i], kScores, where + "per_bin[" + std::to_string(i) + "].", file);
    if (k == "per_group" && v.is_object())
      for (const auto& [g, gv] : v.items()) check_metric_types(gv, where + "per_group." + g + ".", file);
  }
}

MetricsFile load_metrics(const std::string& dir, const std::string& rel, bool speed) {
  const std::string full = (fs::path(dir) / rel).string();
  if (!fs::exists(full)) throw InputError(full, 0, "named in ablation.json but missing");
  MetricsFile f{rel, read_json_file(full)};
  if (speed)
    require_numbers(f.json, {"imgsz", "fps", "median_ms", "min_ms", "max_ms", "iters", "threads"}, "", full);
  else
    check_metric_types(f.json, "", full);
  return f;
}

}  // namespace

AblationResults load_ablation_results(const std::string& dir) {
  AblationResults r;
  r.dir = dir;
  const std::string mpath = (fs::path(dir) / "ablation.json").string();
  if (!fs::exists(mpath)) throw InputError(mpath, 0, "no ablation manifest (is this a folder written by `omnidist ablate`?)");
  r.manifest = read_json_file(mpath);
  if (const Json* s = json_find(r.manifest, "shift_pp"); s && s->is_array())
    for (const auto& v : *s) r.shift_pp.push_back(v.get<double>());
  const Json* models = json_find(r.manifest, "models");
  if (!models || !models->is_array()) throw InputError(mpath, 0, "'models' must be a list");
  for (const auto& m : *models) {
    ModelResult mr;
    mr.name = str(m, "name");
    if (mr.name.empty()) throw InputError(mpath, 0, "a model without 'name'");
    mr.folder = str(m, "folder", mr.name);
    mr.kind = str(m, "kind", "variant");
    mr.status = str(m, "status", "ok");
    mr.config = str(m, "config");
    mr.boxes_of = str(m, "boxes_of");
    if (const Json* ms = json_find(m, "metrics"); ms && ms->is_object())
      for (const auto& [k, v] : ms->items()) mr.shifts.emplace_back(std::stod(k), load_metrics(dir, v.get<std::string>(), false));
    std::sort(mr.shifts.begin(), mr.shifts.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    if (const std::string sp = str(m, "speed"); !sp.empty()) mr.speed = load_metrics(dir, sp, true);
    if (const Json* tr = json_find(m, "tracking"); tr && tr->is_object())
      for (const auto& [k, v] : tr->items()) mr.tracking.emplace_back(k, load_metrics(dir, v.get<std::string>(), true));
    r.models.push_back(std::move(mr));
  }
  return r;
}

}  // namespace omnidist::report
