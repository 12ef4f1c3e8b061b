#pragma once
// Training from an experiment file with `key=value` overrides, as
// `omnidist train --config FILE key=value ...` (docs/training.md), with
// callbacks at the end of each epoch.
//
//   omnidist::TrainCallbacks cb;
//   cb.on_epoch_end = [](const omnidist::EpochInfo& e) {
//     std::cout << "epoch " << e.epoch + 1 << "/" << e.epochs << "\n";
//     return true;  // false stops the run after this epoch
//   };
//   omnidist::TrainResult r = omnidist::train("configs/experiments/quickstart.yaml", {"train.epochs=5"}, cb);
//   omnidist::Detector det(r.best_ckpt);
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace omnidist {

/// One finished epoch, as results.csv records it.
struct EpochInfo {
  int epoch = 0;   ///< 0-based
  int epochs = 0;  ///< the run's train.epochs
  /// This epoch's values in order: train/ losses, learning rates, val/
  /// losses and metrics/ (on epochs with validation), fitness, …
  std::vector<std::pair<std::string, double>> metrics;
  std::string run_dir;
};

struct TrainCallbacks {
  /// After each epoch, once its validation, results.csv row and checkpoints
  /// are done; returning false stops the run there (as an early stop).
  std::function<bool(const EpochInfo&)> on_epoch_end;
};

struct TrainResult {
  std::string run_dir, last_ckpt, best_ckpt;
  int epochs_done = 0;
  int best_epoch = -1;        ///< 0-based; -1 when no epoch was validated
  double best_fitness = 0;
  bool early_stopped = false;
};

/// Trains the model `config` describes ("" = configs/default.yaml alone) with
/// the overrides applied (paths in the file are relative to it). One process:
/// distributed.nproc > 1 is the `omnidist train --nproc` command's.
TrainResult train(const std::string& config, const std::vector<std::string>& overrides = {},
                  const TrainCallbacks& callbacks = {});

}  // namespace omnidist
