#pragma once
// Per-trainer robustness state (run-folder lock, mid-epoch resume position),
// kept beside the Trainer rather than in trainer.hpp during the parallel
// session so that every engine translation unit need not rebuild; the lead
// may fold these into Trainer members at merge time (docs/training.md).
#include <memory>

#include "omnidist/core/run_lock.hpp"

namespace omnidist::engine {

class Trainer;

struct RunState {
  std::unique_ptr<RunLock> lock;  ///< held for the whole run (rank 0)
  int resume_batch = 0;           ///< mid-epoch resume: first batch of the epoch to run
  int interrupted_at = 0;         ///< > 0: a signal stopped the epoch before this batch
};

/// The state of `t` (created on first use; dropped by Trainer's destructor).
RunState& run_state(const Trainer& t);
void drop_run_state(const Trainer& t);

}  // namespace omnidist::engine
