#pragma once
// Multi-threaded data loader: decode, (cache,) resize, letterbox, augment and
// collate in worker threads, batches delivered in order through a bounded
// prefetch window.
//
// Determinism: the epoch's order is a permutation drawn from (seed, epoch);
// every sample's augmentation draws from an Rng seeded by (seed, epoch,
// dataset index). Batch b is always the same images with the same
// augmentation whatever `workers` is (0 = load in the caller's thread).
// Sharding: all ranks draw the same permutation, pad it (repeating its start)
// to a multiple of world_size and take every world_size-th entry from `rank`,
// so ranks see disjoint samples (exactly once each when N divides evenly) and
// the same number of batches.
// Bad samples (docs/datasets.md) are warned about once, remembered and left
// out of their batch (which is then smaller); an empty batch is skipped.
//
//   Loader loader(Dataset::open("datasets/x", "train"), opts);
//   for (int e = 0; e < epochs; ++e) {
//     loader.start_epoch(e);
//     while (auto b = loader.next()) step(b->images, b->targets);
//   }
#include <memory>
#include <optional>
#include <vector>

#include "omnidist/data/batch_item.hpp"
#include "omnidist/data/collate.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/diagnostics.hpp"
#include "omnidist/data/transforms.hpp"

namespace omnidist::data {

struct LoaderOptions {
  int imgsz = 640;        ///< network input (square); a multiple of stride
  int stride = 32;
  int batch = 16;
  int workers = 2;        ///< threads; 0 = load in next()'s thread
  int prefetch = 4;       ///< batches decoded ahead of the consumer
  bool shuffle = true;
  uint64_t seed = 0;
  int rank = 0, world_size = 1;
  bool cache = false;     ///< keep decoded, resized images in RAM (imgsz² × 3 bytes each)
  TransformOptions augment = TransformOptions::none();
  bool drop_last = false;
  /// Principal point in pixels of the original images; default: the
  /// dataset's calibration, else the image centre.
  std::optional<cv::Point2f> principal_point;

  /// The `data.*` loader keys and `seed`; `train`: train.batch (the global
  /// batch), shuffled, augmented by `hyp.*`; else eval.batch, in order, plain.
  /// Rank, world size and stride are the caller's to set.
  static LoaderOptions from_config(const Config& cfg, bool train);
};

class Loader {
 public:
  Loader(Dataset dataset, LoaderOptions opt);
  ~Loader();
  Loader(const Loader&) = delete;
  Loader& operator=(const Loader&) = delete;

  /// Begin (or restart) an epoch; stops the work of the previous one.
  void start_epoch(int epoch);
  /// The next batch of the epoch in order, or nullopt at its end. Rethrows a
  /// worker's exception (bad input is not one: it is warned about and skipped).
  std::optional<Batch> next();
  size_t batches_per_epoch() const;
  /// Samples per epoch on this rank (before bad samples are left out).
  size_t samples_per_epoch() const;
  /// This rank's dataset indices for `epoch`, in order.
  std::vector<size_t> epoch_indices(int epoch) const;
  /// One sample as a worker makes it (no threads involved).
  std::optional<BatchItem> make_item(size_t index, int epoch) const;

  const Dataset& dataset() const;
  const LoaderOptions& options() const;
  /// Problems met so far (shared by all workers).
  Diagnostics& diagnostics();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace omnidist::data
