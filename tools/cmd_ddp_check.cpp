// `omnidist ddp-check`; `omnidist ddp-check --help` lists the flags declared below, then kMore.
#include <cstdio>

#include "cli.hpp"
#include "omnidist/engine/ddp_selftest.hpp"

namespace {

int run_ddp_check(omnidist::cli::Args& a) {
  int nproc = 1;
  a.option("--nproc", nproc, "local worker processes (without it: this process is one rank of the environment's)");
  omnidist::engine::DdpSelftestOptions o;  // its defaults are the flags' defaults
  a.option("--steps", o.steps, "training steps");
  a.option("--batch", o.global_batch, "global batch");
  a.option("--seed", o.seed, "seed of data and weights");
  a.option("--backend", o.backend, "gloo | nccl");
  a.option("--timeout", o.timeout_s, "collective timeout, seconds");
  a.option("--out", o.out, "rank 0 writes the final weights here");
  a.option("--kill-rank", o.kill_rank, "fault injection: this rank kills itself ...");
  a.option("--kill-after", o.kill_after, "... before this step");
  a.parse();
  if (nproc > 1) return omnidist::cli::relaunch_workers(nproc);
  const auto r = omnidist::engine::run_ddp_selftest(o);
  // Rank 0 says the verdict, on stdout; a mismatch is a failing exit.
  if (const std::string line = r.summary(); !line.empty()) std::printf("%s\n", line.c_str());
  return r.checked && !r.pass ? 1 : 0;
}

const char* const kMore = R"(
A small data-parallel training whose result is exactly checkable (see
engine/ddp_selftest.hpp); used by the distributed tests and to check a
cluster's set-up (run it under the cluster's launcher without --nproc).
)";
}  // namespace

OD_COMMAND_NAMED(ddp_check, "ddp-check", "check data-parallel training: N processes must match 1 (distributed set-up test)", kMore, run_ddp_check);
