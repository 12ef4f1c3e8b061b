#include <catch2/catch.hpp>

#include <cstdlib>
#include <set>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "omnidist/core/progress.hpp"
#include "omnidist/core/runtime.hpp"

TEST_CASE("mix_seed spreads and is deterministic", "[core]") {
  using omnidist::mix_seed;
  CHECK(mix_seed(1, 2, 3) == mix_seed(1, 2, 3));
  std::set<uint64_t> s;
  for (uint64_t e = 0; e < 10; ++e)
    for (uint64_t i = 0; i < 100; ++i) s.insert(mix_seed(42, e, i));
  CHECK(s.size() == 1000);
}

TEST_CASE("setup_threads applies the count", "[core]") {
  CHECK(omnidist::setup_threads(1) == 1);
  CHECK(omnidist::setup_threads(0) == omnidist::hardware_threads());
}

TEST_CASE("tune_allocator serves large blocks from the heap instead of fresh mappings", "[core]") {
#if defined(__GLIBC__) && (__GLIBC__ > 2 || __GLIBC_MINOR__ >= 33)
  ::setenv("OMNIDIST_MALLOC", "system", 1);
  CHECK_FALSE(omnidist::tune_allocator());  // the opt-out leaves glibc alone
  ::unsetenv("OMNIDIST_MALLOC");
  const size_t n = size_t(64) << 20;  // above glibc's largest mmap threshold (32 MiB)
  auto mapped = [] { return mallinfo2().hblkhd; };
  size_t before = mapped();
  auto* p = static_cast<volatile char*>(std::malloc(n));
  p[0] = 1;
  CHECK(mapped() >= before + n);  // default glibc: a fresh mapping, unmapped on free
  std::free(const_cast<char*>(p));
  REQUIRE(omnidist::tune_allocator());
  before = mapped();
  p = static_cast<volatile char*>(std::malloc(n));
  p[0] = 1;
  CHECK(mapped() == before);  // tuned: from the heap, reused after free
  std::free(const_cast<char*>(p));
#else
  SUCCEED("not glibc: tune_allocator() is a no-op");
#endif
}

TEST_CASE("progress bar shows counts, rate and ETA", "[core]") {
  omnidist::ProgressBar bar("epoch 1/2", 10, "img");
  bar.update(5, "loss 0.5");
  std::string line = bar.render(10);
  CHECK(line.find("5/10") != std::string::npos);
  CHECK(line.find("img/s") != std::string::npos);
  CHECK(line.find("ETA") != std::string::npos);
  CHECK(line.find("loss 0.5") != std::string::npos);
  CHECK(omnidist::ProgressBar::format_duration(3725) == "1:02:05");
  CHECK(omnidist::ProgressBar::format_duration(65) == "01:05");
  bar.finish();
}
