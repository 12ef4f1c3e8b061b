#pragma once
// Sub-command registry and a small flag parser shared by the thin CLI files.
// Each tools/cmd_<name>.cpp registers itself:
//   OD_COMMAND(info, "print the layer table of a model", kUsage, run_info);
// where `int run_info(omnidist::cli::Args& a)`.
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace omnidist::cli {

/// Parsed command line: `--key value`, `--flag`, `--key=value`, bare
/// `key=value` overrides (for configs) and positionals, in order.
class Args {
 public:
  Args(int argc, char** argv, int first);
  /// Value of --name or `fallback`; marks the flag as used.
  std::string get(const std::string& name, const std::string& fallback = "");
  std::optional<std::string> opt(const std::string& name);
  int get_int(const std::string& name, int fallback);
  double get_double(const std::string& name, double fallback);
  bool flag(const std::string& name);  ///< true when --name was given (no value)
  std::string require(const std::string& name);  ///< error naming the flag if absent
  const std::vector<std::string>& positionals() const { return positional_; }
  const std::vector<std::string>& overrides() const { return overrides_; }
  /// `threads=N` / `log_level=L` from --threads / --log-level (also in overrides()).
  const std::vector<std::string>& runtime_overrides() const { return runtime_overrides_; }
  /// The key=value arguments the user typed (overrides() without the runtime ones).
  std::vector<std::string> user_overrides() const {
    std::vector<std::string> v;
    for (const auto& o : overrides_)
      if (!is_runtime_override(o)) v.push_back(o);
    return v;
  }
  static bool is_runtime_override(const std::string& ov) {
    return ov.rfind("threads=", 0) == 0 || ov.rfind("log_level=", 0) == 0;
  }
  /// Throws naming every flag that no code asked for (typos fail loudly).
  void finish() const;

 private:
  std::map<std::string, std::string> values_;
  std::map<std::string, bool> used_;
  std::vector<std::string> positional_;
  std::vector<std::string> overrides_;
  std::vector<std::string> runtime_overrides_;
};

using CommandFn = std::function<int(Args&)>;
struct Command {
  std::string name, help;  ///< help: one line for `omnidist --help`
  std::string usage;       ///< the whole text of `omnidist <name> --help`
  CommandFn fn;
};

std::map<std::string, Command>& registry();
/// The process's original argv (for re-launching workers).
std::vector<std::string>& raw_argv();
/// Run this very command in `nproc` worker processes (without --nproc) and
/// return their combined exit code; the workers see RANK/WORLD_SIZE/...
int relaunch_workers(int nproc, const std::vector<std::string>& extra_args = {});
struct Registrar {
  Registrar(const std::string& name, const std::string& help, const std::string& usage, CommandFn fn) {
    registry()[name] = Command{name, help, usage, std::move(fn)};
  }
};

}  // namespace omnidist::cli

#define OD_COMMAND(name, help, usage, fn) \
  static ::omnidist::cli::Registrar od_registrar_##name(#name, help, usage, fn)
/// For command names that are not identifiers (e.g. "ddp-check").
#define OD_COMMAND_NAMED(ident, name, help, usage, fn) \
  static ::omnidist::cli::Registrar od_registrar_##ident(name, help, usage, fn)
