#include "omnidist/engine/resume.hpp"

#include <filesystem>
#include <regex>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/config_resume.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/json_io.hpp"
#include "omnidist/engine/config_paths.hpp"

namespace omnidist::engine {
namespace fs = std::filesystem;

const std::vector<std::string>& resumable_keys() {
  static const std::vector<std::string> k = {"train.epochs", "threads",        "log_level", "data.workers",
                                             "train.patience", "distributed.nproc"};
  return k;
}

std::string run_status(const std::string& run_dir) {
  const fs::path p = fs::path(run_dir) / "status.json";
  if (!fs::exists(p)) return "unknown";
  try {
    return read_json_file(p.string()).value("status", "unknown");
  } catch (const std::exception&) {
    return "unknown";
  }
}

void write_run_status(const std::string& run_dir, const std::string& status, int epochs_done, int epochs) {
  Json j;
  j["status"] = status;
  j["epoch"] = epochs_done;
  j["epochs"] = epochs;
  write_json_file((fs::path(run_dir) / "status.json").string(), j);
}

std::string no_checkpoint_message(const std::string& run_dir) {
  const fs::path dir(run_dir);
  std::string s = "--resume: no last.ckpt to resume from (the run stopped before its first epoch was saved)";
  if (fs::exists(dir / "best.ckpt"))
    return s + "; the folder holds best.ckpt: start a new run from it with model.weights=" +
           (dir / "best.ckpt").string();
  return s + "; start the run again (omnidist train --config " + (dir / "config.yaml").string() +
         ", or with the same command without --resume after removing " + run_dir + ")";
}

std::string describe_config_difference(const Config& saved, const Config& live, const std::vector<std::string>& keys,
                                       const std::string& folder) {
  auto text = [](const Config& c, const std::string& k) {
    if (!c.has(k)) return std::string("(absent)");
    std::string s = YAML::Dump(c.node(k));
    for (auto& ch : s)
      if (ch == '\n') ch = ' ';
    return s;
  };
  std::string out;
  for (const auto& k : keys)
    out += (out.empty() ? "" : "; ") + k + ": saved " + text(saved, k) + ", now " + text(live, k);
  return out + " (saved in " + (fs::path(folder) / "config.yaml").string() + ")";
}

namespace {

std::string join_keys(const std::vector<std::string>& keys) {
  std::string s;
  for (const auto& k : keys) s += (s.empty() ? "" : ", ") + k;
  return s;
}

bool is_resumable(const std::string& assignment) {
  const std::string key = assignment.substr(0, assignment.find('='));
  for (const auto& k : resumable_keys())
    if (key == k || key.rfind(k + ".", 0) == 0) return true;
  return false;
}

// The saved config (defaults first, for runs older than a key) ⊕ the
// resumable overrides; project and name point at the folder itself.
Config saved_config(const fs::path& run_dir, const std::vector<std::string>& overrides) {
  const fs::path yaml = run_dir / "config.yaml";
  if (!fs::exists(yaml)) throw InputError(yaml.string(), 0, "--resume: not a run folder (no config.yaml)");
  if (!fs::exists(run_dir / "last.ckpt"))
    throw InputError((run_dir / "last.ckpt").string(), 0, no_checkpoint_message(run_dir.string()));
  Config cfg(merge_yaml(Config::defaults().root(), Config::from_string(read_file(yaml.string()), yaml.string()).root()));
  absolutize_paths(cfg, {""});  // runs saved before paths were stored absolute
  Config changed(YAML::Clone(cfg.root()));  // Config copies share their YAML nodes
  for (const auto& o : overrides) changed.apply_override(o);
  absolutize_paths(changed, {""});  // a path given relative to here names the same file
  std::vector<std::string> refused;
  for (const auto& k : Config::diff(cfg, changed))
    if (!is_resumable(k + "=")) refused.push_back(k);
  if (!refused.empty())
    throw ConfigError(refused.front(), "--resume continues the run with its saved config: " +
                                           describe_config_difference(cfg, changed, refused, run_dir.string()) +
                                           "; only " + join_keys(resumable_keys()) +
                                           " may change (start a new run for other changes)");
  cfg = changed;
  cfg.set("project", YAML::Node(run_dir.parent_path().string()));
  cfg.set("name", YAML::Node(run_dir.filename().string()));
  return cfg;
}

// A finished run continues only toward more epochs than it trained.
void refuse_finished(const fs::path& run_dir, const Config& cfg) {
  if (run_status(run_dir.string()) != "finished") return;
  const Json s = read_json_file((run_dir / "status.json").string());
  const int done = s.value("epoch", 0), epochs = cfg.get<int>("train.epochs");
  if (epochs <= done)
    throw InputError(run_dir.string(), 0, "--resume: the run finished (" + std::to_string(done) + "/" +
                                              std::to_string(s.value("epochs", done)) +
                                              " epochs); add train.epochs=N (N > " + std::to_string(done) +
                                              ") to train it further");
}

fs::path as_run_dir(const std::string& where) {
  fs::path p = fs::absolute(where).lexically_normal();
  if (p.has_filename() && p.extension() == ".ckpt") p = p.parent_path();
  if (p.filename().empty()) p = p.parent_path();
  if (!fs::is_directory(p)) throw InputError(where, 0, "--resume: no such run folder");
  return p;
}

// Runs of `name` in `project`: name, name2, name3, ... that hold a last.ckpt.
std::vector<fs::path> runs_named(const fs::path& project, const std::string& name) {
  std::vector<fs::path> out;
  if (!fs::is_directory(project)) return out;
  const std::regex numbered(std::regex_replace(name, std::regex(R"([.^$|()\[\]{}*+?\\])"), R"(\$&)") + R"(\d*)");
  for (const auto& e : fs::directory_iterator(project))
    if (e.is_directory() && std::regex_match(e.path().filename().string(), numbered) &&
        fs::exists(e.path() / "last.ckpt"))
      out.push_back(e.path());
  return out;
}

}  // namespace

ResumePlan plan_resume_at(const std::string& where, const std::vector<std::string>& overrides) {
  const fs::path dir = as_run_dir(where);
  ResumePlan p{dir.string(), saved_config(dir, overrides)};
  refuse_finished(dir, p.cfg);
  return p;
}

ResumePlan plan_resume_latest(const Config& requested, const std::vector<std::string>& overrides) {
  const fs::path project = fs::absolute(requested.get<std::string>("project"));
  const std::string name = requested.get<std::string>("name");
  fs::path newest;
  std::vector<std::string> finished;
  for (const auto& dir : runs_named(project, name)) {
    if (run_status(dir.string()) == "finished") {
      finished.push_back(dir.string());
      continue;
    }
    if (newest.empty() || fs::last_write_time(dir / "last.ckpt") > fs::last_write_time(newest / "last.ckpt"))
      newest = dir;
  }
  if (newest.empty()) {
    // Nothing saved yet: the trainer's own checks name what is wrong (a run
    // still in progress holds the folder's lock; else no checkpoint).
    if (finished.empty()) return {(project / name).string(), requested};
    throw InputError(finished.front(), 0, "--resume: no unfinished run of '" + name +
                                              "' (this one finished); to train a finished run further: omnidist "
                                              "train --resume " + finished.front() + " train.epochs=N");
  }
  ResumePlan p{newest.string(), saved_config(newest, overrides)};
  std::vector<std::string> ignore = resumable_keys();
  // project and name point at the run found; model.nc / model.d_max are
  // filled in from the dataset when training starts (the trainer compares them then).
  for (const char* k : {"project", "name", "model.nc", "model.d_max"}) ignore.push_back(k);
  Config asked(YAML::Clone(requested.root()));
  absolutize_paths(asked, {""});
  const auto d = resume_config_diff(p.cfg, asked, ignore);
  if (!d.empty())
    throw ConfigError(d.front(), "--resume: the config differs from the run's: " +
                                     describe_config_difference(p.cfg, asked, d, newest.string()) +
                                     "; continue that run as saved with: omnidist train --resume " + newest.string());
  return p;
}

}  // namespace omnidist::engine
