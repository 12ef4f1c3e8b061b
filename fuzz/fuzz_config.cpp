// Experiment config loader (core/config.cpp): YAML text, then after a NUL
// byte one `key=value` override per line, loaded over the built-in defaults
// with validation, as `omnidist train` does.
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "fuzz_common.hpp"
#include "omnidist/core/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace omnidist;
  std::string text = fuzz::as_text(data, size), ov;
  if (auto z = text.find('\0'); z != std::string::npos) {
    ov = text.substr(z + 1);
    text.resize(z);
  }
  std::vector<std::string> overrides;
  std::istringstream is(ov);
  for (std::string line; std::getline(is, line);)
    if (!line.empty()) overrides.push_back(line);
  // Config::load reads a file (bases resolve next to it).
  static const std::string dir =
      (std::filesystem::temp_directory_path() / ("omnidist_fuzz_config." + std::to_string(::getpid()))).string();
  static const bool made = (::mkdir(dir.c_str(), 0700), true);
  (void)made;
  const std::string path = dir + "/exp.yaml";
  { std::ofstream(path, std::ios::binary | std::ios::trunc) << text; }
  return fuzz::run_guarded([&] {
    Config c = Config::load(path, overrides);
    Config::from_string(c.dump(), "dump");  // what a run folder stores must read back
  });
}
