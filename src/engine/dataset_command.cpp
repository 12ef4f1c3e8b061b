#include "omnidist/engine/dataset_command.hpp"

#include <algorithm>
#include <chrono>

#include "omnidist/core/config.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/dataset_check.hpp"

namespace omnidist::engine {

DatasetCheckOutcome check_dataset_folder(const std::string& dir, int threads, bool progress, long max_issues) {
  const auto r = data::check_dataset(dir, threads, progress);
  return {data::format_check_report(r, max_issues), r.ok()};
}

namespace {

// The paper's fisheye training: rotation ±180° about the principal point,
// vertical flips with probability 0.5, the defaults' colour and horizontal flips.
data::TransformOptions fisheye_augmentation() {
  data::TransformOptions o;
  o.rotate = 180;
  o.flipud = 0.5f;
  return o;
}

data::TransformOptions bench_augmentation(const std::string& name) {
  if (name == "fisheye") return fisheye_augmentation();
  if (name == "none") return data::TransformOptions::none();
  return data::TransformOptions::from_config(Config::load(name));
}

// Reads n batches, starting new epochs as needed; the seconds it took.
double read_batches(data::Loader& loader, int n, int& epoch, long long& images) {
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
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
}

}  // namespace

LoaderBenchResult bench_loader(const LoaderBenchRequest& r) {
  LoaderBenchResult out;
  out.loader = r.loader;
  out.loader.augment = bench_augmentation(r.augment);
  auto ds = data::Dataset::open(r.dir, r.split);
  out.loader.augment.roll = ds.config().equirect() ? 1.f : 0.f;
  data::Loader loader(ds, out.loader);
  // Warm-up (page cache, and the RAM cache when asked), then timing.
  int epoch = 0;
  long long warm = 0;
  read_batches(loader, std::max(1, out.loader.cache ? int(loader.batches_per_epoch()) : 2), epoch, warm);
  out.seconds = read_batches(loader, r.batches, epoch, out.images);
  return out;
}

}  // namespace omnidist::engine
