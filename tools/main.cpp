// omnidist: dispatcher. Sub-commands live in tools/cmd_*.cpp.
#include <c10/util/Exception.h>
#include <torch/version.h>

#include <opencv2/core/version.hpp>

#include <cstdio>
#include <iostream>

#include "cli.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/logging.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/core/text.hpp"
#include "omnidist/core/version.hpp"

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
    std::vector<std::string> names;
    for (const auto& [name, c] : reg) names.push_back(name);
    std::fprintf(stderr, "omnidist: unknown command '%s'%s\n\n", argv[1], did_you_mean(argv[1], names).c_str());
    usage();
    return 2;
  }
  try {
    cli::Args args(it->first, it->second.help, it->second.more, std::vector<std::string>(argv + 2, argv + argc));
    return it->second.fn(args);  // the command declares its flags and calls args.parse()
  } catch (const cli::HelpShown&) {
    return 0;
  } catch (const Interrupted& e) {
    std::fprintf(stderr, "omnidist %s: %s\n", argv[1], e.what());
    return e.exit_code();
  } catch (const c10::Error& e) {  // LibTorch errors: the message without the C++ backtrace
    std::fprintf(stderr, "omnidist %s: error: %s\n", argv[1], e.what_without_backtrace());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "omnidist %s: error: %s\n", argv[1], e.what());
    return 1;
  }
}
