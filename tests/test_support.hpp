#pragma once
// Shared helpers for the test binaries (header-only, no torch).
#include <unistd.h>

#include <cstdlib>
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

/// True under CI (.ci/run sets OMNIDIST_REQUIRE_ALL=1, after setup installed
/// every dependency): a test that cannot find one fails instead of skipping.
inline bool require_all_dependencies() {
  const char* e = std::getenv("OMNIDIST_REQUIRE_ALL");
  return e && std::string(e) == "1";
}

}  // namespace omnidist::test

// Visible skips (ctest reports these tests as "Skipped": the line matches the
// SKIP_REGULAR_EXPRESSION set in CMakeLists.txt). Use inside a TEST_CASE.
//   OD_SKIP_CPU("no native bf16")          this CPU lacks a feature: a skip everywhere
//   OD_SKIP_MISSING("pdflatex not found")  a dependency is absent: a skip on a bare
//                                          developer build, a failure under OMNIDIST_REQUIRE_ALL=1
#define OD_SKIP_CPU(msg)                     \
  do {                                       \
    WARN("OMNIDIST-SKIPPED (this CPU): " << msg); \
    return;                                  \
  } while (0)
#define OD_SKIP_MISSING(msg)                                                              \
  do {                                                                                    \
    if (::omnidist::test::require_all_dependencies())                                     \
      FAIL("missing dependency (OMNIDIST_REQUIRE_ALL=1 requires every one): " << msg);    \
    WARN("OMNIDIST-SKIPPED (missing dependency): " << msg);                               \
    return;                                                                               \
  } while (0)
