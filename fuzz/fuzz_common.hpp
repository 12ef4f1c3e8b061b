#pragma once
// Shared by the libFuzzer targets: an input is either accepted or rejected
// with omnidist::Error (which names file/line/key). Anything else escaping a
// parser (a std::exception from a library, a crash, a sanitizer report) is a
// finding: the target aborts so libFuzzer saves the input.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include <spdlog/spdlog.h>

#include "omnidist/core/error.hpp"

namespace omnidist::fuzz {

// Diagnostics also log each problem: silence them, printing is most of an
// execution's time otherwise.
inline const bool kQuiet = (spdlog::set_level(spdlog::level::off), true);

template <typename F>
int run_guarded(F&& f) {
  try {
    f();
  } catch (const omnidist::Error&) {
    // expected: a named rejection
  } catch (const std::exception& e) {
    std::fprintf(stderr, "unexpected exception (not omnidist::Error): %s\n", e.what());
    std::abort();
  }
  return 0;
}

inline std::string as_text(const uint8_t* data, size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

}  // namespace omnidist::fuzz
