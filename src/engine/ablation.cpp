#include "omnidist/engine/ablation.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/utsname.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <set>

#include "ablation_internal.hpp"
#include "omnidist/core/machine.hpp"
#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/data/convert.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/dataset_config.hpp"
#include "omnidist/data/synth.hpp"
#include "omnidist/engine/trainer.hpp"
#include "omnidist/eval/report.hpp"
#include "omnidist/model/torch_compat.hpp"

namespace omnidist::engine {

namespace fs = std::filesystem;
using namespace ablation_detail;

namespace ablation_detail {

std::string join(const std::string& a, const std::string& b) { return (fs::path(a) / b).string(); }

std::string metrics_rel(const std::string& folder, double px) {
  if (px == 0) return folder + "/metrics.json";
  return fmt::format("{}/shift_{:g}/metrics.json", folder, px);
}

std::vector<double> shifts_for(const AblationPlan& p, bool equirect) {
  // A principal-point shift is a fisheye rig error; the equirect twin is
  // remapped with the nominal centre, so its input has no such shift to apply.
  if (equirect) return {0};
  std::vector<double> s{0};
  for (double v : p.shift_pp)
    if (v != 0) s.push_back(v);
  return s;
}

}  // namespace ablation_detail

namespace {

std::string str_or(const YAML::Node& n, const std::string& key, const std::string& fallback) {
  return n && n[key] && !n[key].IsNull() ? n[key].as<std::string>() : fallback;
}

std::vector<std::string> str_list(const YAML::Node& n, const std::string& key) {
  std::vector<std::string> out;
  if (!n) return out;
  if (!n.IsSequence()) throw ConfigError(key, "must be a list");
  for (const auto& v : n) out.push_back(v.as<std::string>());
  return out;
}

std::string folder_of(const std::string& name) {
  std::string f;
  for (char c : name) {
    if (std::isalnum(static_cast<unsigned char>(c))) f += char(std::tolower(static_cast<unsigned char>(c)));
    else if (c == '+') f += "c";
    else if (!f.empty() && f.back() != '-') f += '-';
  }
  return f;
}

std::string now_utc() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

bool is_done(const std::string& run) { return fs::exists(join(run, "train.done")) && fs::exists(join(run, "best.ckpt")); }

// An existing equirectangular twin must have been converted from this
// ablation's dataset (its dataset.yaml records the source folder).
void check_twin_source(const AblationPlan& p) {
  const auto twin = data::read_dataset_config(p.dataset_yaml(true));
  const auto it = twin.info.find("source");
  if (it == twin.info.end()) return;
  const auto norm = [](const fs::path& f) { return fs::weakly_canonical(fs::absolute(f)).lexically_normal(); };
  const fs::path source = norm(fs::path(p.dataset_yaml(false)).parent_path());
  if (norm(it->second) != source)
    throw ConfigError("ablation.dataset.equirect", p.equirect_dataset + " was converted from " + it->second +
                                                       ", not from " + source.string() +
                                                       ": name another twin folder, or remove that one");
}

void prepare_datasets(const AblationPlan& p) {
  if (!fs::exists(p.dataset_yaml(false))) {
    if (!p.synth || p.synth.IsNull())
      throw ConfigError("ablation.dataset.path", p.dataset_yaml(false) + " does not exist and no ablation.dataset.synth is given");
    data::SynthOptions o;
    o.preset = str_or(p.synth, "preset", "loaf");
    o.n = p.synth["n"] ? p.synth["n"].as<int>() : 500;
    o.seed = p.synth["seed"] ? p.synth["seed"].as<uint64_t>() : 0;
    o.imgsz = p.synth["imgsz"] ? p.synth["imgsz"].as<int>() : 512;
    o.perturb = p.synth["perturb"] ? p.synth["perturb"].as<double>() : 1.0;
    // Rig range (the generalization study; data/synth.hpp).
    if (p.synth["height_range"]) o.height_range = p.synth["height_range"].as<std::vector<double>>();
    if (p.synth["tilt_deg"]) o.tilt_deg = p.synth["tilt_deg"].as<double>();
    if (p.synth["pp_shift"]) o.pp_shift_px = p.synth["pp_shift"].as<double>();
    if (p.synth["lens"]) o.lens = p.synth["lens"].as<std::string>();
    o.out = fs::is_directory(p.dataset) || fs::path(p.dataset).extension() != ".yaml" ? p.dataset
                                                                                     : fs::path(p.dataset).parent_path().string();
    o.progress = false;
    o.overwrite = true;  // no dataset.yaml there: what is left is an interrupted generation of this one
    spdlog::info("ablation: generating {} ({} images, preset {})", o.out, o.n, o.preset);
    data::generate_synth_dataset(o);
  }
  bool need_eq = false;
  for (const auto& v : p.variants) need_eq = need_eq || v.equirect;
  if (need_eq && fs::exists(p.dataset_yaml(true))) check_twin_source(p);
  if (need_eq && !fs::exists(p.dataset_yaml(true))) {
    data::EquirectConvertOptions o;
    o.threads = hardware_threads();
    spdlog::info("ablation: converting {} to its equirectangular twin {}", p.dataset, p.equirect_dataset);
    data::convert_to_equirect(p.dataset, p.equirect_dataset, o);
  }
}

Config variant_config(const AblationPlan& p, const AblationVariant& v) {
  std::vector<std::string> ov = p.train_overrides;
  ov.insert(ov.end(), v.overrides.begin(), v.overrides.end());
  ov.push_back("project=" + p.out);
  ov.push_back("name=" + v.folder);
  ov.push_back("train.exist_ok=true");  // the manifest names this folder: never a numbered copy
  ov.push_back("data.dataset=" + p.dataset_yaml(v.equirect));
  return Config::load(v.config, ov);
}

void train_variant(const AblationPlan& p, const AblationVariant& v) {
  const Config cfg = variant_config(p, v);
  const std::string run = join(p.out, v.folder);
  const bool resume = fs::exists(join(run, "last.ckpt"));
  spdlog::info("ablation: {} {} ({})", resume ? "resuming" : "training", v.name, run);
  apply_runtime(cfg);
  Trainer trainer(cfg, resume);
  trainer.train();
  write_file_atomic(join(run, "train.done"), now_utc() + "\n");
}

Json model_entry(const AblationPlan& p, const std::string& name, const std::string& folder, const std::string& kind,
                 const std::vector<double>& shifts, const std::string& status, const std::string& boxes_of) {
  Json e = Json::object();
  e["name"] = Json(name);
  e["folder"] = Json(folder);
  e["kind"] = Json(kind);
  e["boxes_of"] = Json(boxes_of);
  Json metrics = Json::object();
  for (double s : shifts) {
    const std::string rel = metrics_rel(folder, s);
    if (fs::exists(join(p.out, rel))) metrics[fmt::format("{:g}", s)] = Json(rel);
  }
  e["metrics"] = Json(metrics);
  if (fs::exists(join(p.out, folder + "/config.yaml"))) e["config"] = Json(folder + "/config.yaml");
  if (fs::exists(join(p.out, folder + "/speed.json"))) e["speed"] = Json(folder + "/speed.json");
  Json tracking = Json::object();
  for (const auto& q : p.sequences)
    if (const std::string rel = folder + "/track_" + q.name + "/metrics.json"; fs::exists(join(p.out, rel)))
      tracking[q.name] = Json(rel);
  if (!tracking.empty()) e["tracking"] = tracking;
  std::string st = status;
  if (st.empty()) st = metrics.empty() ? "not run: not evaluated yet" : "ok";
  e["status"] = Json(st);
  return Json(e);
}

}  // namespace

const AblationVariant* AblationPlan::variant(const std::string& n) const {
  for (const auto& v : variants)
    if (v.name == n || v.folder == n) return &v;
  return nullptr;
}

std::string AblationPlan::dataset_yaml(bool equirect) const {
  const std::string d = equirect ? equirect_dataset : dataset;
  return fs::path(d).extension() == ".yaml" ? d : join(d, "dataset.yaml");
}

namespace {
// `<dataset folder>-equirect` beside it: another dataset gets a twin of its own.
std::string default_twin_folder(const std::string& dataset) {
  fs::path src = fs::path(dataset).extension() == ".yaml" ? fs::path(dataset).parent_path() : fs::path(dataset);
  if (src.filename().empty()) src = src.parent_path();
  return (src.parent_path() / (src.filename().string() + "-equirect")).string();
}
}  // namespace

namespace {

// A variant or baseline with a key outside `known` (a typo, or a name with a
// comma left unquoted in a flow mapping) is an error naming the key.
void check_entry_keys(const YAML::Node& n, const std::string& where, const std::vector<std::string>& known) {
  if (!n.IsMap()) throw ConfigError(where, "every entry must be a mapping");
  for (const auto& kv : n) {
    const std::string k = kv.first.as<std::string>();
    if (std::find(known.begin(), known.end(), k) != known.end()) continue;
    std::string list;
    for (const auto& x : known) list += (list.empty() ? "" : ", ") + x;
    throw ConfigError(where, "unknown key '" + k + "' in " + n["name"].as<std::string>("an entry") + " (known: " + list +
                                 "; quote a name that holds a comma)");
  }
}

void parse_speed(const YAML::Node& s, AblationPlan& p) {
  if (!s) return;
  p.speed = !s["enabled"] || s["enabled"].as<bool>();
  if (s["imgsz"]) p.speed_imgsz = s["imgsz"].as<int>();
  if (s["iters"]) p.speed_iters = s["iters"].as<int>();
  if (s["warmup"]) p.speed_warmup = s["warmup"].as<int>();
  if (s["precision"]) p.speed_precision = s["precision"].as<std::string>();
}

void parse_tracking(const YAML::Node& t, AblationPlan& p) {
  if (!t) return;
  if (t["bins"]) p.tracking_bins = t["bins"].as<std::vector<double>>();
  if (!t["sequences"] || !t["sequences"].IsSequence())
    throw ConfigError("ablation.tracking.sequences", "must be a list of {name, path, synth}");
  for (const auto& n : t["sequences"]) {
    AblationSequence q;
    q.name = str_or(n, "name", "");
    q.path = str_or(n, "path", "");
    if (q.name.empty() || q.path.empty()) throw ConfigError("ablation.tracking.sequences", "every sequence needs name and path");
    if (n["synth"]) q.synth = n["synth"];
    p.sequences.push_back(q);
  }
}

// A baseline's estimator, parsed through the registry of distance sources:
// any but the learned head, which is the variant itself.
eval::DistanceSource baseline_source(const AblationBaseline& b) {
  if (b.name.empty() || b.estimator.empty())
    throw ConfigError("ablation.baselines", "every baseline needs a name and estimator geometric|depth-model");
  const auto source = eval::parse_distance_source(b.estimator, "ablation.baselines." + b.name + ".estimator");
  if (source == eval::DistanceSource::kLearned)
    throw ConfigError("ablation.baselines." + b.name + ".estimator",
                      "a baseline scores another estimator than the variant's learned head (geometric|depth-model)");
  return source;
}

}  // namespace

AblationPlan AblationPlan::from_config(const Config& c, const std::vector<std::string>& extra) {
  const YAML::Node a = c.node("ablation");
  if (!a || !a.IsMap() || a.size() == 0) throw ConfigError("ablation", "missing: an ablation file needs an `ablation:` section");
  AblationPlan p;
  p.name = str_or(a, "name", "");
  if (p.name.empty()) throw ConfigError("ablation.name", "missing");
  p.out = str_or(a, "out", "runs/ablation-" + p.name);
  const YAML::Node d = a["dataset"];
  if (!d || !d["path"]) throw ConfigError("ablation.dataset.path", "missing");
  p.dataset = d["path"].as<std::string>();
  p.equirect_dataset = str_or(d, "equirect", default_twin_folder(p.dataset));
  if (d["synth"]) p.synth = d["synth"];  // yaml-cpp: assigning a missing node throws
  p.train_overrides = str_list(a["train_overrides"], "ablation.train_overrides");
  p.train_overrides.insert(p.train_overrides.end(), extra.begin(), extra.end());
  if (!a["variants"] || !a["variants"].IsSequence() || a["variants"].size() == 0)
    throw ConfigError("ablation.variants", "must be a non-empty list of {name, config, overrides, equirect}");
  std::set<std::string> folders;
  for (const auto& n : a["variants"]) {
    check_entry_keys(n, "ablation.variants", {"name", "folder", "config", "overrides", "equirect"});
    AblationVariant v;
    v.name = str_or(n, "name", "");
    v.config = str_or(n, "config", "");
    if (v.name.empty() || v.config.empty()) throw ConfigError("ablation.variants", "every variant needs name and config");
    v.folder = str_or(n, "folder", folder_of(v.name));
    v.overrides = str_list(n["overrides"], "ablation.variants." + v.name + ".overrides");
    v.equirect = n["equirect"] && n["equirect"].as<bool>();
    if (!folders.insert(v.folder).second) throw ConfigError("ablation.variants", "folder '" + v.folder + "' used twice");
    p.variants.push_back(v);
  }
  for (const auto& n : a["baselines"]) {
    check_entry_keys(n, "ablation.baselines", {"name", "folder", "estimator", "boxes_of", "depth_model"});
    AblationBaseline b;
    b.name = str_or(n, "name", "");
    b.estimator = str_or(n, "estimator", "");
    b.boxes_of = str_or(n, "boxes_of", "");
    b.source = baseline_source(b);
    const AblationVariant* v = p.variant(b.boxes_of);
    if (!v) throw ConfigError("ablation.baselines." + b.name + ".boxes_of", "names no variant: '" + b.boxes_of + "'");
    if (v->equirect) throw ConfigError("ablation.baselines." + b.name + ".boxes_of", "baselines need a fisheye variant");
    b.boxes_of = v->name;
    b.folder = str_or(n, "folder", folder_of(b.name));
    if (!folders.insert(b.folder).second) throw ConfigError("ablation.baselines", "folder '" + b.folder + "' used twice");
    if (n["depth_model"]) b.depth_model = n["depth_model"];
    p.baselines.push_back(b);
  }
  if (const YAML::Node e = a["eval"]) {
    p.split = str_or(e, "split", p.split);
    if (e["shift_pp"]) p.shift_pp = e["shift_pp"].as<std::vector<double>>();
    p.group_by = str_or(e, "group_by", p.group_by);
    if (p.group_by != "auto" && p.group_by != "condition" && p.group_by != "none")
      throw ConfigError("ablation.eval.group_by", "auto | condition | none, got '" + p.group_by + "'");
  }
  parse_speed(a["speed"], p);
  parse_tracking(a["tracking"], p);
  return p;
}

std::string resolve_group_by(const AblationPlan& p, const std::string& dataset_yaml) {
  if (p.group_by == "none") return "";
  if (p.group_by == "condition") return "condition";
  const auto ds = data::Dataset::open(dataset_yaml, p.split);
  std::set<std::string> conds;
  for (const auto& r : ds.refs())
    if (!r.condition.empty()) conds.insert(r.condition);
  return conds.size() >= 2 ? "condition" : "";
}

Json machine_info() {
  Json m = Json::object();
  struct utsname u {};
  if (uname(&u) == 0)
    m["uname"] = Json(std::string(u.sysname) + " " + u.release + " " + u.version + " " + u.machine);
  m["cores"] = Json(hardware_threads());
  m["cpu"] = Json(cpu_model_name());
  m["isa"] = Json(cpu_isa());
  m["libtorch"] = Json(model::compat::torch_version());
  m["threads"] = Json(at::get_num_threads());
  m["device"] = Json(torch::cuda::is_available() ? std::string("cuda") : std::string("cpu"));
  m["date"] = Json(now_utc());
  return Json(m);
}

// ablation.json. The manifest describes what is on disk, so that an --only
// run or a killed run still yields a complete, honest report.
std::string write_manifest(const AblationPlan& p, std::map<std::string, std::string>& status) {
  Json man = Json::object();
  man["name"] = Json(p.name);
  man["dataset"] = Json(p.dataset_yaml(false));
  if (!p.equirect_dataset.empty()) man["equirect_dataset"] = Json(p.dataset_yaml(true));
  man["split"] = Json(p.split);
  Json shifts = Json::array(), tov = Json::array(), models = Json::array();
  for (double s : shifts_for(p, false)) shifts.push_back(Json(s));
  for (const auto& t : p.train_overrides) tov.push_back(Json(t));
  man["shift_pp"] = Json(shifts);
  man["train_overrides"] = Json(tov);
  man["machine"] = machine_info();
  for (const auto& v : p.variants)
    models.push_back(model_entry(p, v.name, v.folder, "variant", shifts_for(p, v.equirect), status[v.name], ""));
  for (const auto& b : p.baselines) {
    std::string st = status[b.name];
    if (st.empty() && b.source == eval::DistanceSource::kDepthModel && depth_model_file(b.depth_model).empty())
      st = "not run: no depth model given";
    models.push_back(model_entry(p, b.name, b.folder, "baseline", shifts_for(p, false), st, b.boxes_of));
  }
  man["models"] = Json(models);
  const std::string path = join(p.out, "ablation.json");
  write_json_file(path, man);
  return path;
}

AblationOutcome run_ablation(const AblationPlan& p, const AblationOptions& o) {
  AblationOutcome res;
  res.out = p.out;
  make_dirs(p.out);
  if (!o.only.empty()) {
    bool found = p.variant(o.only) != nullptr;
    for (const auto& b : p.baselines) found = found || b.name == o.only || b.folder == o.only;
    if (!found) throw Error("--only: '" + o.only + "' is no variant or baseline of ablation " + p.name);
  }
  auto selected = [&](const std::string& name, const std::string& folder) {
    return o.only.empty() || o.only == name || o.only == folder;
  };
  prepare_datasets(p);
  std::map<std::string, std::string> status;
  for (const auto& v : p.variants) {
    if (!selected(v.name, v.folder)) continue;
    try {
      bool fresh = false;
      if (is_done(join(p.out, v.folder))) {
        res.skipped.push_back(v.name);
      } else {
        train_variant(p, v);
        res.trained.push_back(v.name);
        fresh = true;
      }
      // Metrics of a model trained now replace any left from an earlier run.
      evaluate_variant(p, v, o.reeval || fresh);
      if (p.speed) time_variant(p, v, o.reeval);
      if (!v.equirect)
        for (const auto& q : p.sequences) track_variant(p, v, q, o.reeval || fresh);
    } catch (const std::exception& e) {
      spdlog::error("ablation: {} failed: {}", v.name, e.what());
      res.failed.push_back(v.name + ": " + e.what());
      status[v.name] = std::string("failed: ") + e.what();
    }
  }
  for (const auto& b : p.baselines) {
    if (!selected(b.name, b.folder)) continue;
    try {
      const bool fresh = std::find(res.trained.begin(), res.trained.end(), b.boxes_of) != res.trained.end();
      status[b.name] = evaluate_baseline(p, b, o.reeval || fresh);
      if (p.speed && b.source == eval::DistanceSource::kDepthModel && status[b.name].empty())
        if (const std::string why = time_depth_baseline(p, b, o.reeval || fresh); !why.empty())
          spdlog::warn("ablation: {} speed {}", b.name, why);
    } catch (const std::exception& e) {
      spdlog::error("ablation: {} failed: {}", b.name, e.what());
      res.failed.push_back(b.name + ": " + e.what());
      status[b.name] = std::string("failed: ") + e.what();
    }
  }
  res.manifest = write_manifest(p, status);
  return res;
}

}  // namespace omnidist::engine
