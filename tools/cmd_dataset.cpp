// `omnidist dataset`; its usage text (kUsage, below) is what `omnidist dataset --help` prints.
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

int run_check(cli::Args& a, const std::string& dir) {
  int threads = a.get_int("threads", 0);
  long max_issues = a.get_int("max-issues", -1);
  bool quiet = a.flag("quiet");
  a.finish();
  if (threads <= 0) threads = hardware_threads();
  auto r = data::check_dataset(dir, threads, !quiet);
  std::fputs(data::format_check_report(r, max_issues).c_str(), stdout);
  return r.ok() ? 0 : 1;
}

int run_bench(cli::Args& a, const std::string& dir) {
  data::LoaderOptions o;
  o.imgsz = a.get_int("imgsz", 512);
  o.workers = a.get_int("workers", 2);
  o.batch = a.get_int("batch", 16);
  o.prefetch = a.get_int("prefetch", 4);
  o.cache = a.flag("cache");
  int batches = a.get_int("batches", 30);
  std::string split = a.get("split", "train");
  std::string aug = a.get("augment", "fisheye");
  a.finish();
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
  const auto& pos = a.positionals();
  if (pos.size() != 2 || (pos[0] != "check" && pos[0] != "bench"))
    throw Error("usage: omnidist dataset check DIR [--threads N] [--max-issues N]");
  return pos[0] == "check" ? run_check(a, pos[1]) : run_bench(a, pos[1]);
}

const char* const kUsage = R"(omnidist dataset check DIR [--threads N] [--max-issues N]
  validate every split; summary and every problem (file:line); exit 1 on problems.
omnidist dataset bench DIR [--imgsz 512] [--workers N] [--batch 16] [--batches 30]
                           [--split train] [--augment fisheye|none|CONFIG.yaml] [--cache]
  (not listed in the help) loader throughput in images/s.
)";
}  // namespace

OD_COMMAND(dataset, "validate a dataset and summarise it: dataset check DIR", kUsage, run_dataset);
