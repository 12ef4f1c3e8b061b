#pragma once
// A small, exactly checkable data-parallel training (an MLP on a synthetic
// regression, loss = mean over the batch) that runs through the same process
// group, broadcast and gradient averaging as the trainer. Used by
// `omnidist ddp-check` and the distributed tests: N processes on a global
// batch must give the weights of 1 process on the same batch.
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

/// Runs as the rank given by the environment (DistEnv::from_env()).
void run_ddp_selftest(const DdpSelftestOptions& o);

}  // namespace omnidist::engine
