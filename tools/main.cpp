// omnidist: dispatcher. Sub-commands live in tools/cmd_*.cpp.
#include <c10/util/Exception.h>
#include <torch/version.h>

#include <opencv2/core/version.hpp>

#include <cctype>
#include <cstdio>
#include <iostream>

#include "cli.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/version.hpp"
#include "omnidist/core/logging.hpp"
#include "omnidist/core/runtime.hpp"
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
  if (r.exit_code != 0) std::fprintf(stderr, "omnidist: distributed run failed: %s\n", r.reason.c_str());
  return r.exit_code;
}

Args::Args(int argc, char** argv, int first) {
  // Flags that never take a value; everything else starting with -- does.
  static const char* kBool[] = {"no-distance", "camera-height", "fuse", "channels-last",
                                "resume", "quiet", "verbose", "no-fuse",
                                "force", "polygons", "deploy", "cache", "list", "dynamic-batch", "with-nms",
                                "train", "autocast"};
  auto is_bool = [](const std::string& n) {
    for (auto* b : kBool)
      if (n == b) return true;
    return false;
  };
  // key.sub=value: a dotted identifier before the first '='.
  auto is_override = [](const std::string& a) {
    auto eq = a.find('=');
    if (eq == std::string::npos || eq == 0) return false;
    for (size_t k = 0; k < eq; ++k) {
      char c = a[k];
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.')) return false;
    }
    return std::isalpha(static_cast<unsigned char>(a[0])) != 0;
  };
  for (int i = first; i < argc; ++i) {
    std::string a = argv[i];
    if (a.rfind("--", 0) == 0) {
      std::string name = a.substr(2), val = "";
      auto eq = name.find('=');
      if (eq != std::string::npos) {
        val = name.substr(eq + 1);
        name = name.substr(0, eq);
      } else if (!is_bool(name) && i + 1 < argc) {
        val = argv[++i];
      } else if (!is_bool(name)) {
        throw Error("flag --" + name + " needs a value");
      }
      values_[name] = val;
      used_[name] = false;
    } else if (is_override(a)) {
      overrides_.push_back(a);
    } else {
      positional_.push_back(a);
    }
  }
  // The common flags are overrides of the config keys they name, so every
  // command (and every config a command loads) sees the same value.
  for (auto [flag, key] : {std::pair{"threads", "threads"}, std::pair{"log-level", "log_level"}}) {
    auto it = values_.find(flag);
    if (it == values_.end()) continue;
    used_[flag] = true;
    runtime_overrides_.push_back(std::string(key) + "=" + it->second);
    overrides_.push_back(runtime_overrides_.back());
  }
}
std::optional<std::string> Args::opt(const std::string& n) {
  auto it = values_.find(n);
  if (it == values_.end()) return std::nullopt;
  used_[n] = true;
  return it->second;
}
std::string Args::get(const std::string& n, const std::string& fb) {
  auto v = opt(n);
  return v ? *v : fb;
}
int Args::get_int(const std::string& n, int fb) {
  auto v = opt(n);
  if (!v) return fb;
  try {
    return std::stoi(*v);
  } catch (...) {
    throw Error("flag --" + n + ": expected an integer, got '" + *v + "'");
  }
}
double Args::get_double(const std::string& n, double fb) {
  auto v = opt(n);
  if (!v) return fb;
  try {
    return std::stod(*v);
  } catch (...) {
    throw Error("flag --" + n + ": expected a number, got '" + *v + "'");
  }
}
bool Args::flag(const std::string& n) { return opt(n).has_value(); }
std::string Args::require(const std::string& n) {
  auto v = opt(n);
  if (!v || v->empty()) throw Error("missing required flag --" + n);
  return *v;
}
void Args::finish() const {
  std::string bad;
  for (auto& [k, u] : used_)
    if (!u) bad += (bad.empty() ? "--" : ", --") + k;
  if (!bad.empty()) throw Error("unknown flag(s): " + bad);
}

}  // namespace omnidist::cli

static const char* const kCommonFlags =
    "\ncommon flags: --threads N (default: all cores), --log-level debug|info|warn\n";
static bool is_help(const char* arg) { return std::string(arg) == "--help" || std::string(arg) == "-h"; }

static void usage() {
  std::printf("usage: omnidist <command> [flags]\n\ncommands:\n");
  for (auto& [name, c] : omnidist::cli::registry())
    std::printf("  %-10s %s\n", name.c_str(), c.help.c_str());
  std::printf("%s", kCommonFlags);
  std::printf("omnidist <command> --help: that command's flags\n");
}

int main(int argc, char** argv) {
  using namespace omnidist;
  tune_allocator();  // before the first large tensor (core/runtime.hpp)
  if (argc >= 2 && (std::string(argv[1]) == "--version" || std::string(argv[1]) == "version")) {
    std::printf("omnidist %s (LibTorch %s, OpenCV %s)\n", kVersion, TORCH_VERSION, CV_VERSION);
    return 0;
  }
  if (argc < 2 || is_help(argv[1])) {
    usage();
    return argc < 2 ? 1 : 0;
  }
  for (int i = 0; i < argc; ++i) cli::raw_argv().push_back(argv[i]);
  auto& reg = cli::registry();
  auto it = reg.find(argv[1]);
  if (it == reg.end()) {
    std::fprintf(stderr, "omnidist: unknown command '%s'\n\n", argv[1]);
    usage();
    return 2;
  }
  for (int i = 2; i < argc; ++i)
    if (is_help(argv[i])) {
      std::printf("%s\n\n%s%s", it->second.help.c_str(), it->second.usage.c_str(), kCommonFlags);
      return 0;
    }
  try {
    cli::Args args(argc, argv, 2);
    // Commands that load a config apply it again (apply_runtime) once loaded.
    apply_runtime(Config::defaults(args.runtime_overrides()));
    return it->second.fn(args);
  } catch (const c10::Error& e) {  // LibTorch errors: the message without the C++ backtrace
    std::fprintf(stderr, "omnidist %s: error: %s\n", argv[1], e.what_without_backtrace());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "omnidist %s: error: %s\n", argv[1], e.what());
    return 1;
  }
}
