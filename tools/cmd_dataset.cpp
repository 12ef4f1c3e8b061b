// `omnidist dataset`; `omnidist dataset --help` lists the flags declared below, then kMore.
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>

#include "cli.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/data/dataset_check.hpp"
#include "omnidist/data/loader.hpp"

namespace {

using namespace omnidist;

const char* const kCheck = "dataset check", *const kBench = "dataset bench";

int run_check(cli::Args& a, const std::string& dir, long max_issues, bool quiet) {
  const int threads = a.threads() > 0 ? a.threads() : hardware_threads();
  auto r = data::check_dataset(dir, threads, !quiet);
  std::fputs(data::format_check_report(r, max_issues).c_str(), stdout);
  return r.ok() ? 0 : 1;
}

struct BenchFlags {
  data::LoaderOptions o;
  int batches = 30;
  std::string split = "train", aug = "fisheye";
};

int run_bench(const std::string& dir, BenchFlags& f) {
  data::LoaderOptions& o = f.o;
  const int batches = f.batches;
  const std::string &split = f.split, &aug = f.aug;
  if (aug == "fisheye") {  // the paper's fisheye training: rotation, flips, colour
    o.augment = data::TransformOptions();
    o.augment.rotate = 180;
    o.augment.flipud = 0.5f;
  } else if (aug == "none") {
    o.augment = data::TransformOptions::none();
  } else {
    o.augment = data::TransformOptions::from_config(Config::load(aug));
  }
  auto ds = data::Dataset::open(dir, split);
  o.augment.roll = ds.config().equirect() ? 1.f : 0.f;
  data::Loader loader(ds, o);
  // Warm-up epoch part (page cache, and the RAM cache when asked), then timing.
  using clock = std::chrono::steady_clock;
  int epoch = 0;
  auto pass = [&](int n, int64_t& images) {
    auto t0 = clock::now();
    int done = 0;
    while (done < n) {
      loader.start_epoch(epoch++);
      while (done < n) {
        auto b = loader.next();
        if (!b) break;
        images += b->size();
        ++done;
      }
    }
    return std::chrono::duration<double>(clock::now() - t0).count();
  };
  int64_t warm = 0, images = 0;
  pass(std::max(1, o.cache ? int(loader.batches_per_epoch()) : 2), warm);
  double secs = pass(batches, images);
  std::printf("loader bench: %s split %s, imgsz %d, batch %d, workers %d, augment %s%s: "
              "%lld images in %.2f s = %.1f images/s\n",
              dir.c_str(), split.c_str(), o.imgsz, o.batch, o.workers, aug.c_str(),
              o.cache ? ", cache" : "", (long long)images, secs, double(images) / secs);
  return 0;
}

int run_dataset(cli::Args& a) {
  long max_issues = -1;
  bool quiet = false;
  a.option("--max-issues", max_issues, "list at most N problems (-1: all)")->group(kCheck);
  a.flag("--quiet", quiet, "no progress bar")->group(kCheck);
  BenchFlags b;
  b.o.imgsz = 512;  // the other loader defaults are the flags' defaults
  a.option("--imgsz", b.o.imgsz, "letterbox size")->group(kBench);
  a.option("--workers", b.o.workers, "loader threads")->group(kBench);
  a.option("--batch", b.o.batch, "images per batch")->group(kBench);
  a.option("--prefetch", b.o.prefetch, "batches decoded ahead")->group(kBench);
  a.flag("--cache", b.o.cache, "keep decoded images in RAM")->group(kBench);
  a.option("--batches", b.batches, "batches timed")->group(kBench);
  a.option("--split", b.split, "split to read")->group(kBench);
  a.option("--augment", b.aug, "fisheye | none | CONFIG.yaml (its augmentation keys)")->group(kBench);
  a.operands("what", "check DIR | bench DIR");
  a.parse();
  const auto& pos = a.positionals();
  if (pos.size() != 2 || (pos[0] != "check" && pos[0] != "bench"))
    throw Error("usage: omnidist dataset check DIR [--threads N] [--max-issues N]");
  const bool check = pos[0] == "check";
  a.reject_group(check ? kBench : kCheck, std::string("is a flag of ") + (check ? kBench : kCheck));
  return check ? run_check(a, pos[1], max_issues, quiet) : run_bench(pos[1], b);
}

const char* const kMore = R"(
omnidist dataset check DIR: validate every split; summary and every problem
(file:line); exit 1 on problems (--threads: worker threads).
omnidist dataset bench DIR: loader throughput in images/s.
)";
}  // namespace

OD_COMMAND(dataset, "validate a dataset and summarise it: dataset check DIR", kMore, run_dataset);
