#pragma once
// What a run stores in its checkpoints beyond the weights (class names, the
// calibration it was trained with) and the inference-only best.ckpt.
#include <string>
#include <vector>

#include "omnidist/core/config.hpp"
#include "omnidist/model/checkpoint.hpp"

namespace omnidist::engine {

class Trainer;

/// Class names, checkpoint kind and the calibration text of the dataset
/// `dataset` (dataset.yaml or its folder; when it has one) into `c.strings`.
void add_run_info(model::Checkpoint& c, const std::string& dataset, const std::vector<std::string>& names,
                  bool training);

/// best.ckpt: the trainer's EMA (else model) weights (half precision when
/// `fp16`: train.best_precision), config, names, calibration; no optimizer,
/// RNG or counters (model/checkpoint_slim.hpp).
void save_inference_checkpoint(Trainer& t, const std::string& path, bool fp16);

/// Removes `<path>.tmp.<pid>` copies left by a process that is gone (a kill
/// while `calibrate` or `quantize` rewrote the checkpoint), saying so; a live
/// process's copy is left alone. Returns how many were removed.
int remove_dead_temp_copies(const std::string& path);

}  // namespace omnidist::engine
