#pragma once
// `omnidist dataset`: a dataset folder's check (every split, every problem
// with its file and line) and the loader's throughput on one of its splits.
//
//   const auto c = check_dataset_folder("datasets/synth-ulm", 2, /*progress=*/true, /*max_issues=*/-1);
//   LoaderBenchRequest r;  r.dir = "datasets/synth-ulm";  r.loader.imgsz = 512;
//   const LoaderBenchResult b = bench_loader(r);   // b.images / b.seconds images/s
#include <string>

#include "omnidist/data/loader.hpp"

namespace omnidist::engine {

struct DatasetCheckOutcome {
  std::string report;  ///< the summary and the problems (at most max_issues; -1: all)
  bool ok = true;      ///< no problem found
};
DatasetCheckOutcome check_dataset_folder(const std::string& dir, int threads, bool progress, long max_issues);

struct LoaderBenchRequest {
  std::string dir;                ///< dataset.yaml or its folder
  std::string split = "train";
  /// fisheye (the paper's: rotation ±180°, vertical flips) | none | a config file whose
  /// hyp.* augmentation keys are read; equirect datasets add the azimuth roll.
  std::string augment = "fisheye";
  data::LoaderOptions loader;     ///< size, batch, workers, prefetch, cache
  int batches = 30;               ///< batches timed, after a warm-up
};
struct LoaderBenchResult {
  long long images = 0;
  double seconds = 0;
  data::LoaderOptions loader;  ///< as run (the augmentation resolved)
};
/// Reads a warm-up first (two batches, or a whole epoch with the RAM cache,
/// so that it is filled), then times `batches` batches over as many epochs as
/// they take.
LoaderBenchResult bench_loader(const LoaderBenchRequest& r);

}  // namespace omnidist::engine
