#pragma once
// A small, exactly checkable data-parallel training (an MLP on a synthetic
// regression, loss = mean over the batch) that runs through the same process
// group, broadcast and gradient averaging as the trainer. Used by
// `omnidist ddp-check` and the distributed tests: N processes on a global
// batch must give the weights of 1 process on the same batch.
#include <cstdint>
#include <string>

namespace omnidist::engine {

struct DdpSelftestOptions {
  int steps = 5;
  int global_batch = 8;
  uint64_t seed = 0;
  std::string backend = "gloo";
  int timeout_s = 60;
  std::string out;          ///< rank 0 writes the final weights here (torch::pickle_save)
  int kill_rank = -1;       ///< this rank SIGKILLs itself ...
  int kill_after = -1;      ///< ... before this step (fault-injection tests)
};

struct DdpSelftestResult {
  int world_size = 1;
  bool checked = false;    ///< rank 0 of a world of > 1 compared with 1 process
  bool pass = false;       ///< checked, equal to 1 process within 1e-5 rel / 1e-6 abs, and moved
  double max_diff = 0;     ///< max |w_N - w_1|
  double moved = 0;        ///< max |w_1 - w_init|: the training did something
  std::string summary() const;  ///< "ddp-check PASS: 2 processes match 1 (...)" / FAIL / nothing to compare
};

/// Runs as the rank given by the environment (DistEnv::from_env()). Rank 0 of
/// a data-parallel world then trains the same steps alone and compares.
DdpSelftestResult run_ddp_selftest(const DdpSelftestOptions& o);

}  // namespace omnidist::engine
