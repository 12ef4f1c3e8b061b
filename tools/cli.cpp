// cli::Args: CLI11 with the project's conventions (see cli.hpp).
#include "cli.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cstdio>

#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/core/text.hpp"
#include "omnidist/engine/launcher.hpp"

namespace omnidist::cli {

std::map<std::string, Command>& registry() {
  static std::map<std::string, Command> r;
  return r;
}

std::vector<std::string>& raw_argv() {
  static std::vector<std::string> v;
  return v;
}

namespace {

// key.sub=value: a dotted identifier before the first '='.
bool is_override(const std::string& a) {
  auto eq = a.find('=');
  if (eq == std::string::npos || eq == 0) return false;
  for (size_t k = 0; k < eq; ++k) {
    char c = a[k];
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.')) return false;
  }
  return std::isalpha(static_cast<unsigned char>(a[0])) != 0;
}

}  // namespace

Args::Args(const std::string& command, const std::string& help, const std::string& more,
           std::vector<std::string> words)
    : app_(help, "omnidist " + command), command_(command), words_(std::move(words)) {
  std::string footer = more;  // the raw-string paragraphs, without their outer blank lines
  while (!footer.empty() && footer.front() == '\n') footer.erase(0, 1);
  while (!footer.empty() && footer.back() == '\n') footer.pop_back();
  app_.footer(footer);
  app_.get_formatter()->column_width(34);
  // A flag given twice keeps its last value, as it always has.
  app_.option_defaults()->always_capture_default()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  option("--threads", threads_, "intra-op threads (the config key threads; 0 = all cores)")->group("Common flags");
  option("--log-level", log_level_, "trace | debug | info | warn | error (the config key log_level)")
      ->group("Common flags");
}

void Args::operands(const std::string& name, const std::string& help) {
  app_.add_option(name, bare_, help)->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)->default_str("");
  operands_declared_ = true;
}

namespace {

// `epochs=3` where the key is `train.epochs`: Ultralytics' flat keys sit under
// a section here. The error names the key to use (and the value typed).
void refuse_flat_keys(const std::vector<std::string>& overrides) {
  const Config defaults = Config::defaults();
  for (const auto& o : overrides) {
    const std::string key = o.substr(0, o.find('=')), value = o.substr(o.find('=') + 1);
    if (key.find('.') != std::string::npos || defaults.has(key)) continue;
    std::vector<std::string> under;
    for (const auto& section : defaults.root())
      if (section.second.IsMap() && section.second[key]) under.push_back(section.first.as<std::string>() + "." + key);
    if (under.empty()) continue;  // Config's own error lists the keys
    std::string alts;
    for (const auto& u : under) alts += (alts.empty() ? "" : " or ") + u + "=" + value;
    throw ConfigError(key, "unknown key; did you mean " + alts + "? (keys sit under their section, "
                           "configs/default.yaml)");
  }
}

}  // namespace

void Args::parse() {
  if (!operands_declared_) app_.add_option("words", bare_)->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)->group("");
  // A required flag has no default to show (--help would say both).
  for (CLI::Option* o : app_.get_options())
    if (o->get_required()) o->default_str("");
  try {
    std::vector<std::string> reversed(words_.rbegin(), words_.rend());  // CLI11 consumes from the back
    app_.parse(reversed);
  } catch (const CLI::CallForHelp&) {
    std::fputs(app_.help().c_str(), stdout);
    throw HelpShown{};
  } catch (const CLI::ParseError& e) {
    throw Error(fmt::format("{}{} (omnidist {} --help lists the flags)", e.what(), suggest_flag(), command_));
  }
  for (const auto& w : bare_) (is_override(w) ? overrides_ : positional_).push_back(w);
  refuse_flat_keys(overrides_);
  // The common flags are overrides of the config keys they name, so every
  // command (and every config a command loads) sees the same value.
  if (threads_) runtime_overrides_.push_back(fmt::format("threads={}", *threads_));
  if (log_level_) runtime_overrides_.push_back("log_level=" + *log_level_);
  overrides_.insert(overrides_.end(), runtime_overrides_.begin(), runtime_overrides_.end());
  // Commands that load a config apply it again (apply_runtime) once loaded.
  apply_runtime(Config::defaults(runtime_overrides_));
}

std::string Args::suggest_flag() const {
  std::vector<std::string> names;
  for (const CLI::Option* o : app_.get_options())
    for (const auto& n : o->get_lnames()) names.push_back("--" + n);
  for (const auto& w : words_) {
    if (w.size() < 3 || w.compare(0, 2, "--") != 0) continue;
    const std::string flag = w.substr(0, w.find('='));
    if (std::find(names.begin(), names.end(), flag) == names.end()) return did_you_mean(flag, names);
  }
  return "";
}

void Args::reject_group(const std::string& group, const std::string& why) const {
  for (const CLI::Option* o : app_.get_options())
    if (o->get_group() == group && o->count() > 0) throw Error(o->get_name() + " " + why);
}

int relaunch_workers(int nproc, const std::vector<std::string>& extra_args) {
  engine::LaunchOptions lo;
  lo.nproc = nproc;
  lo.argv.push_back(engine::self_exe());
  const auto& a = raw_argv();
  for (size_t i = 1; i < a.size(); ++i) {
    if (a[i] == "--nproc") {
      ++i;
      continue;
    }
    if (a[i].rfind("--nproc=", 0) == 0) continue;
    lo.argv.push_back(a[i]);
  }
  lo.argv.insert(lo.argv.end(), extra_args.begin(), extra_args.end());
  auto r = engine::launch_local(lo);
  if (r.exit_code > 128)
    std::fprintf(stderr, "omnidist: distributed run interrupted: %s\n", r.reason.c_str());
  else if (r.exit_code != 0)
    std::fprintf(stderr, "omnidist: distributed run failed: %s\n", r.reason.c_str());
  return r.exit_code;
}

}  // namespace omnidist::cli
