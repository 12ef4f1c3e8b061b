#pragma once
// The settings the training loop, its hooks and the validator act on: the
// train.* keys (and distributed.sync_bn, and the eval.* keys validation
// scores with) read from the config once, at the end of the trainer's setup,
// when train.precision holds what runs. No hook, no step and no validation
// reads the config itself (docs/architecture.md "a key is read in one place").
#include <string>

#include "omnidist/engine/eval_options.hpp"

namespace omnidist {
class Config;
}

namespace omnidist::engine {

/// train.precision_mode: how a low-precision step runs (engine/low_precision_copy.hpp):
/// on a bf16/fp16 copy of the fp32 masters, under autocast, or auto (the copy
/// on the CPU, autocast on CUDA).
enum class PrecisionMode { kAuto, kCopy, kAutocast };

struct TrainSettings {
  // the loop
  bool freeze_bn = false;     ///< train.freeze_bn: BatchNorm in eval mode while training
  double grad_clip = 0;       ///< train.grad_clip: max gradient norm (0: off)
  int max_bad_steps = 0;      ///< train.max_bad_steps: non-finite steps skipped before the run stops
  // the hooks
  int val_interval = 1;       ///< train.val_interval (validated every N epochs and the last)
  int save_period = -1;       ///< train.save_period: epoch_N.ckpt every N epochs (<= 0: never)
  int patience = 0;           ///< train.patience: early stop after N epochs without a better fitness (0: off)
  bool sync_bn = false;       ///< distributed.sync_bn: average BatchNorm statistics over ranks each epoch
  bool plots = true;          ///< train.plots: mosaics, results.png, the final validation plots
  bool tensorboard = true;    ///< train.tensorboard: events.out.tfevents.*
  std::string precision;      ///< train.precision as resolved (what runs: fp32, bf16 or fp16)
  PrecisionMode precision_mode = PrecisionMode::kAuto;  ///< train.precision_mode
  bool best_fp16 = false;     ///< train.best_precision == fp16: best.ckpt's weights in half precision
  std::string run_name;       ///< name: the run's title on its plots
  // the validator
  double fitness_dist_weight = 0;  ///< train.fitness_dist_weight
  EvalOptions eval;                ///< eval.*, data.imgsz / workers: how validation scores

  /// ConfigError naming the key for a value outside its choices
  /// (train.best_precision: fp32 or fp16; train.precision_mode: auto, copy
  /// or autocast).
  static TrainSettings from_config(const Config& cfg);
};

}  // namespace omnidist::engine
