#include "omnidist/report/results.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"

namespace omnidist::report {

namespace fs = std::filesystem;
using data::Json;

const MetricsFile* ModelResult::at_shift(double px) const {
  for (const auto& [s, f] : shifts)
    if (std::abs(s - px) < 1e-9) return &f;
  return nullptr;
}

double metric(const Json& j, const std::vector<std::string>& path) {
  const Json* cur = &j;
  for (const auto& k : path) {
    cur = cur->find(k);
    if (!cur) return NAN;
  }
  return cur->is_number() ? cur->as_number() : NAN;
}

std::string shift_key(double px) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", px);
  return buf;
}

namespace {

std::string str(const Json& j, const std::string& key, const std::string& fallback = "") {
  const Json* v = j.find(key);
  return v && v->is_string() ? v->as_string() : fallback;
}

MetricsFile load_metrics(const std::string& dir, const std::string& rel) {
  const std::string full = (fs::path(dir) / rel).string();
  if (!fs::exists(full)) throw InputError(full, 0, "named in ablation.json but missing");
  return MetricsFile{rel, Json::parse(read_file(full), full)};
}

}  // namespace

AblationResults load_ablation_results(const std::string& dir) {
  AblationResults r;
  r.dir = dir;
  const std::string mpath = (fs::path(dir) / "ablation.json").string();
  if (!fs::exists(mpath)) throw InputError(mpath, 0, "no ablation manifest (is this a folder written by `omnidist ablate`?)");
  r.manifest = Json::parse(read_file(mpath), mpath);
  if (const Json* s = r.manifest.find("shift_pp"); s && s->is_array())
    for (const auto& v : s->as_array()) r.shift_pp.push_back(v.as_number());
  const Json* models = r.manifest.find("models");
  if (!models || !models->is_array()) throw InputError(mpath, 0, "'models' must be a list");
  for (const auto& m : models->as_array()) {
    ModelResult mr;
    mr.name = str(m, "name");
    if (mr.name.empty()) throw InputError(mpath, 0, "a model without 'name'");
    mr.folder = str(m, "folder", mr.name);
    mr.kind = str(m, "kind", "variant");
    mr.status = str(m, "status", "ok");
    mr.config = str(m, "config");
    mr.boxes_of = str(m, "boxes_of");
    if (const Json* ms = m.find("metrics"); ms && ms->is_object())
      for (const auto& [k, v] : ms->as_object()) mr.shifts.emplace_back(std::stod(k), load_metrics(dir, v.as_string()));
    std::sort(mr.shifts.begin(), mr.shifts.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    if (const std::string sp = str(m, "speed"); !sp.empty()) mr.speed = load_metrics(dir, sp);
    r.models.push_back(std::move(mr));
  }
  return r;
}

}  // namespace omnidist::report
