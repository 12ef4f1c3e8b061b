// `omnidist dataset`; `omnidist dataset --help` lists the flags declared below, then kMore.
#include <cstdio>

#include "cli.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/engine/dataset_command.hpp"

namespace {

using namespace omnidist;

const char* const kCheck = "dataset check", *const kBench = "dataset bench";

int run_check(cli::Args& a, const std::string& dir, long max_issues, bool quiet) {
  const int threads = a.threads() > 0 ? a.threads() : hardware_threads();
  const auto c = engine::check_dataset_folder(dir, threads, !quiet, max_issues);
  std::fputs(c.report.c_str(), stdout);
  return c.ok ? 0 : 1;
}

int run_bench(engine::LoaderBenchRequest& r) {
  const auto b = engine::bench_loader(r);
  const auto& o = b.loader;
  std::printf("loader bench: %s split %s, imgsz %d, batch %d, workers %d, augment %s%s: "
              "%lld images in %.2f s = %.1f images/s\n",
              r.dir.c_str(), r.split.c_str(), o.imgsz, o.batch, o.workers, r.augment.c_str(),
              o.cache ? ", cache" : "", b.images, b.seconds, double(b.images) / b.seconds);
  return 0;
}

int run_dataset(cli::Args& a) {
  long max_issues = -1;
  bool quiet = false;
  a.option("--max-issues", max_issues, "list at most N problems (-1: all)")->group(kCheck);
  a.flag("--quiet", quiet, "no progress bar")->group(kCheck);
  engine::LoaderBenchRequest b;
  b.loader.imgsz = 512;  // the other loader defaults are the flags' defaults
  a.option("--imgsz", b.loader.imgsz, "letterbox size")->group(kBench);
  a.option("--workers", b.loader.workers, "loader threads")->group(kBench);
  a.option("--batch", b.loader.batch, "images per batch")->group(kBench);
  a.option("--prefetch", b.loader.prefetch, "batches decoded ahead")->group(kBench);
  a.flag("--cache", b.loader.cache, "keep decoded images in RAM")->group(kBench);
  a.option("--batches", b.batches, "batches timed")->group(kBench);
  a.option("--split", b.split, "split to read")->group(kBench);
  a.option("--augment", b.augment, "fisheye | none | CONFIG.yaml (its augmentation keys)")->group(kBench);
  a.operands("what", "check DIR | bench DIR");
  a.parse();
  const auto& pos = a.positionals();
  if (pos.size() != 2 || (pos[0] != "check" && pos[0] != "bench"))
    throw Error("usage: omnidist dataset check DIR [--threads N] [--max-issues N]");
  const bool check = pos[0] == "check";
  a.reject_group(check ? kBench : kCheck, std::string("is a flag of ") + (check ? kBench : kCheck));
  b.dir = pos[1];
  return check ? run_check(a, pos[1], max_issues, quiet) : run_bench(b);
}

const char* const kMore = R"(
omnidist dataset check DIR: validate every split; summary and every problem
(file:line); exit 1 on problems (--threads: worker threads).
omnidist dataset bench DIR: loader throughput in images/s.
)";
}  // namespace

OD_COMMAND(dataset, "validate a dataset and summarise it: dataset check DIR", kMore, run_dataset);
