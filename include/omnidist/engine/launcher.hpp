#pragma once
// Local multi-process launcher (`omnidist train --nproc N`): starts N copies of
// a command with RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR, MASTER_PORT set,
// waits, and ends the whole run as soon as one worker fails: the others get
// SIGTERM, then SIGKILL after a grace period. A run therefore ends with an
// error in bounded time instead of hanging on a dead peer. SIGINT / SIGTERM
// sent to the launcher are forwarded to every worker once (the workers run in
// process groups of their own); workers that stop on such a signal exit with
// 128 + signal after rank 0 saved last.ckpt, and so does the launcher.
#include <string>
#include <vector>

namespace omnidist::engine {

struct LaunchOptions {
  int nproc = 1;
  std::vector<std::string> argv;  ///< program and arguments for every worker
  int master_port = 0;            ///< 0 = pick a free port on 127.0.0.1
  int grace_s = 10;               ///< SIGTERM → SIGKILL delay for the survivors
  int save_grace_s = 300;         ///< after an interrupted worker: time the others get to stop and save
};

struct LaunchResult {
  int exit_code = 0;        ///< 0 when every worker succeeded; 128 + signal when interrupted
  int failed_rank = -1;     ///< first worker that failed
  std::string reason;       ///< e.g. "rank 1 killed by signal 9"
};

LaunchResult launch_local(const LaunchOptions& o);
/// A TCP port on 127.0.0.1 that was free a moment ago.
int free_port();
/// Path of the running executable (/proc/self/exe).
std::string self_exe();

}  // namespace omnidist::engine
