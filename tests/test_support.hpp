#pragma once
// Shared helpers for the test binaries (header-only, no torch).
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace omnidist::test {

/// A fresh, empty temporary folder unique to this process and `name`.
inline std::filesystem::path temp_dir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() /
           ("omnidist_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

inline void write_text(const std::filesystem::path& p, const std::string& s) {
  std::filesystem::create_directories(p.parent_path());
  std::ofstream(p) << s;
}

}  // namespace omnidist::test
