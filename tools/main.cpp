// omnidist: dispatcher. Sub-commands live in tools/cmd_*.cpp.
#include <cstdio>
#include <iostream>

#include "cli.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/logging.hpp"
#include "omnidist/core/runtime.hpp"

namespace omnidist::cli {

std::map<std::string, Command>& registry() {
  static std::map<std::string, Command> r;
  return r;
}

Args::Args(int argc, char** argv, int first) {
  // Flags that never take a value; everything else starting with -- does.
  static const char* kBool[] = {"no-distance", "camera-height", "fuse", "channels-last",
                                "resume", "help", "quiet", "verbose", "no-fuse",
                                "force", "polygons", "deploy", "cache", "list"};
  auto is_bool = [](const std::string& n) {
    for (auto* b : kBool)
      if (n == b) return true;
    return false;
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
    } else if (a.find('=') != std::string::npos && a.find('/') == std::string::npos) {
      overrides_.push_back(a);
    } else {
      positional_.push_back(a);
    }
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

static void usage() {
  std::printf("usage: omnidist <command> [flags]\n\ncommands:\n");
  for (auto& [name, c] : omnidist::cli::registry())
    std::printf("  %-10s %s\n", name.c_str(), c.help.c_str());
  std::printf("\ncommon flags: --threads N (default: all cores), --log-level debug|info|warn\n");
}

int main(int argc, char** argv) {
  using namespace omnidist;
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    usage();
    return argc < 2 ? 1 : 0;
  }
  auto& reg = cli::registry();
  auto it = reg.find(argv[1]);
  if (it == reg.end()) {
    std::fprintf(stderr, "omnidist: unknown command '%s'\n\n", argv[1]);
    usage();
    return 2;
  }
  try {
    cli::Args args(argc, argv, 2);
    setup_logging(args.get("log-level", "info"));
    setup_threads(args.get_int("threads", 0));
    return it->second.fn(args);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "omnidist %s: error: %s\n", argv[1], e.what());
    return 1;
  }
}
