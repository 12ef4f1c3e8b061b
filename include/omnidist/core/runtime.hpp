#pragma once
// Process-wide runtime set-up: thread pools (LibTorch starts with one intra-op
// thread on Debian's build) and seeding of every RNG we use.
#include <cstdint>

namespace omnidist {

class Config;

/// Set LibTorch intra-op threads and OpenCV's pool; n <= 0 means all cores.
/// Returns the thread count in effect.
int setup_threads(int n);
/// Keep freed large blocks in the process (glibc: no mmap for big blocks, no
/// heap trimming) so that the next forward pass reuses them instead of
/// page-faulting fresh zeroed pages: yolov7-tiny at 640 px on 2 threads went
/// from 135–150 ms to 106–111 ms (bench/python_vs_cpp.sh, docs/performance.md).
/// The price is that the process keeps its peak heap. Call once, first thing
/// in main(); `OMNIDIST_MALLOC=system` leaves the allocator alone. Returns
/// whether anything was changed (false on non-glibc systems).
bool tune_allocator();
/// Seed std, LibTorch's CPU (and CUDA when present) generators.
void seed_everything(uint64_t seed);
/// Threads to use by default: $OMP_NUM_THREADS when set, else the number of
/// hardware cores (>= 1). Two processes that each spin 2 OpenMP threads on 2
/// cores slow each other down by orders of magnitude, so parallel test runs
/// give each test one thread.
int hardware_threads();
/// Mix (seed, a, b) into one well-spread 64-bit seed (SplitMix64); used for
/// per-sample, per-epoch RNG streams that do not depend on thread count.
uint64_t mix_seed(uint64_t seed, uint64_t a = 0, uint64_t b = 0);
/// The one place that applies a resolved config's machine settings: `threads`
/// (intra-op and OpenCV pools; 0 = hardware_threads()) and `log_level`. The
/// CLI's --threads / --log-level are plain overrides of those keys, so the
/// value a command runs with is the config's, whichever command it is. Logs
/// the thread count whenever it changes. Returns the thread count in effect.
int apply_runtime(const Config& cfg);

}  // namespace omnidist
