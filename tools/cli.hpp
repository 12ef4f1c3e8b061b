#pragma once
// Sub-command registry and the flag parser (CLI11) shared by the thin CLI files.
// Each tools/cmd_<name>.cpp registers itself:
//   OD_COMMAND(info, "print the layer table of a model", kMore, run_info);
// and its `int run_info(omnidist::cli::Args& a)` declares its flags where it
// reads them, then parses:
//   int nc = 80;
//   a.option("--nc", nc, "number of classes");
//   a.parse();  // unknown flags, missing values and bad types are errors naming the flag
// `omnidist <name> --help` is generated from those declarations (plus `kMore`).
// Every command also takes --threads and --log-level, which become the config
// overrides threads= and log_level=, and bare `key=value` words, which are
// config overrides; the other bare words are the command's operands.
#include <CLI/CLI.hpp>

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace omnidist::cli {

/// Thrown by Args::parse after printing --help; the dispatcher exits with 0.
struct HelpShown {};

class Args {
 public:
  /// `words`: the command line after the command name.
  Args(const std::string& command, const std::string& help, const std::string& more, std::vector<std::string> words);

  /// --name VALUE into `into` (which holds the default, shown in --help).
  template <typename T>
  CLI::Option* option(const std::string& name, T& into, const std::string& help) {
    return app_.add_option(name, into, help);
  }
  /// --name VALUE, `into` empty when the flag is not given.
  template <typename T>
  CLI::Option* option(const std::string& name, std::optional<T>& into, const std::string& help) {
    return app_.add_option_function<T>(name, [&into](const T& v) { into = v; }, help);
  }
  /// --name (no value): `into` becomes true.
  CLI::Option* flag(const std::string& name, bool& into, const std::string& help) {
    return app_.add_flag(name, into, help);
  }
  /// Lists the bare words in --help (e.g. "RUNS_DIR"); without it the command's
  /// --help does not mention them (it may still read or refuse them).
  void operands(const std::string& name = "overrides",
                const std::string& help = "key=value config overrides (configs/default.yaml lists every key)");

  /// Parses the words against the declarations, then applies --threads / --log-level
  /// (core/runtime.hpp). Error naming the flag on a bad command line; HelpShown after --help.
  void parse();
  /// Error naming the first flag of `group` that was given (flags of another mode).
  void reject_group(const std::string& group, const std::string& why) const;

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
  /// --threads, 0 when not given (commands that size their own worker pools).
  int threads() const { return threads_.value_or(0); }

 private:
  /// "; did you mean '--epochs'?" for the first --word that is no flag here, or "".
  std::string suggest_flag() const;

  CLI::App app_;
  std::string command_;
  std::vector<std::string> words_;
  std::vector<std::string> bare_;  ///< every word that is no flag or flag value, in order
  bool operands_declared_ = false;
  std::optional<int> threads_;
  std::optional<std::string> log_level_;
  std::vector<std::string> positional_;
  std::vector<std::string> overrides_;
  std::vector<std::string> runtime_overrides_;
};

using CommandFn = std::function<int(Args&)>;
struct Command {
  std::string name, help;  ///< help: one line for `omnidist --help`
  std::string more;        ///< what `omnidist <name> --help` prints after the flags
  CommandFn fn;
};

std::map<std::string, Command>& registry();
/// The process's original argv (for re-launching workers).
std::vector<std::string>& raw_argv();
/// Run this very command in `nproc` worker processes (without --nproc) and
/// return their combined exit code; the workers see RANK/WORLD_SIZE/...
int relaunch_workers(int nproc, const std::vector<std::string>& extra_args = {});
struct Registrar {
  Registrar(const std::string& name, const std::string& help, const std::string& more, CommandFn fn) {
    registry()[name] = Command{name, help, more, std::move(fn)};
  }
};

}  // namespace omnidist::cli

#define OD_COMMAND(name, help, more, fn) \
  static ::omnidist::cli::Registrar od_registrar_##name(#name, help, more, fn)
/// For command names that are not identifiers (e.g. "ddp-check").
#define OD_COMMAND_NAMED(ident, name, help, more, fn) \
  static ::omnidist::cli::Registrar od_registrar_##ident(name, help, more, fn)
