#include "omnidist/core/runtime.hpp"

#include <ATen/Context.h>
#include <ATen/Parallel.h>
#include <torch/cuda.h>
#include <torch/utils.h>

#include <opencv2/core.hpp>
#include <cstdlib>
#include <cstring>
#include <thread>

#include <spdlog/spdlog.h>

#include "omnidist/core/config.hpp"
#include "omnidist/core/logging.hpp"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace omnidist {

int hardware_threads() {
  // OMP_NUM_THREADS, when set, is the user's (or the test runner's) budget.
  if (const char* e = std::getenv("OMP_NUM_THREADS"); e && *e) {
    int n = std::atoi(e);
    if (n > 0) return n;
  }
  unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : static_cast<int>(n);
}

bool tune_allocator() {
  if (const char* e = std::getenv("OMNIDIST_MALLOC"); e && std::strcmp(e, "system") == 0) return false;
#if defined(__GLIBC__)
  // glibc serves blocks above its mmap threshold (at most 32 MiB) with fresh
  // mmap()s and unmaps them on free; a detector's activations are 10–200 MB,
  // so every pass would fault in and zero them again. Serve everything from
  // the heap and never trim it: freed blocks are reused like a caching allocator.
  const bool a = mallopt(M_MMAP_MAX, 0) == 1;
  const bool b = mallopt(M_TRIM_THRESHOLD, -1) == 1;
  return a && b;
#else
  return false;
#endif
}

int setup_threads(int n) {
  if (n <= 0) n = hardware_threads();
  at::set_num_threads(n);
  // Inter-op pool can only be set once per process, before first use.
  static bool inter_set = false;
  if (!inter_set) {
    try {
      at::set_num_interop_threads(std::max(1, n / 2));
    } catch (...) {
    }
    inter_set = true;
  }
  cv::setNumThreads(n);
  return at::get_num_threads();
}

int apply_runtime(const Config& cfg) {
  static std::string level_applied;
  const auto level = cfg.get<std::string>("log_level");
  if (level != level_applied) {
    setup_logging(level);
    level_applied = level;
  }
  const int want = cfg.get<int>("threads");
  if (want < 0) throw ConfigError("threads", "must be >= 0 (0 = all cores), got " + std::to_string(want));
  const int before = at::get_num_threads();
  const int n = setup_threads(want);
  static bool logged = false;
  if (!logged || n != before) spdlog::info("runtime: {} intra-op thread{}", n, n == 1 ? "" : "s");
  logged = true;
  return n;
}

uint64_t mix_seed(uint64_t seed, uint64_t a, uint64_t b) {
  auto splitmix = [](uint64_t x) {
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
  };
  return splitmix(splitmix(splitmix(seed) ^ a) ^ (b * 0xD6E8FEB86659FD93ull));
}

void seed_everything(uint64_t seed) {
  std::srand(static_cast<unsigned>(seed));
  torch::manual_seed(seed);
  cv::theRNG().state = seed == 0 ? 1 : seed;
}

}  // namespace omnidist
