// `omnidist ddp-check`; its usage text (kUsage, below) is what `omnidist ddp-check --help` prints.
#include "cli.hpp"
#include "omnidist/engine/ddp_selftest.hpp"

namespace {

int run_ddp_check(omnidist::cli::Args& a) {
  const int nproc = a.get_int("nproc", 1);
  omnidist::engine::DdpSelftestOptions o;
  o.steps = a.get_int("steps", 5);
  o.global_batch = a.get_int("batch", 8);
  o.seed = static_cast<uint64_t>(a.get_int("seed", 0));
  o.backend = a.get("backend", "gloo");
  o.timeout_s = a.get_int("timeout", 60);
  o.out = a.get("out");
  o.kill_rank = a.get_int("kill-rank", -1);
  o.kill_after = a.get_int("kill-after", -1);
  a.finish();
  if (nproc > 1) return omnidist::cli::relaunch_workers(nproc);
  omnidist::engine::run_ddp_selftest(o);
  return 0;
}

const char* const kUsage = R"(omnidist ddp-check --nproc N [--steps S] [--batch B] [--out F] [--kill-rank R --kill-after K]
A small data-parallel training whose result is exactly checkable (see
engine/ddp_selftest.hpp); used by the distributed tests and to check a
cluster's set-up (run it under the cluster's launcher without --nproc).
)";
}  // namespace

OD_COMMAND_NAMED(ddp_check, "ddp-check", "check data-parallel training: N processes must match 1 (distributed set-up test)", kUsage, run_ddp_check);
