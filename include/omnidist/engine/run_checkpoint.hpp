#pragma once
// What a run stores in its checkpoints beyond the weights (class names, the
// calibration it was trained with), the inference-only best.ckpt, and
// resolving the paths a saved config names from any working directory.
#include <string>
#include <vector>

#include "omnidist/core/config.hpp"
#include "omnidist/model/checkpoint.hpp"

namespace omnidist::engine {

class Trainer;

/// Class names, checkpoint kind and the dataset's calibration text (when it
/// has one) into `c.strings`.
void add_run_info(model::Checkpoint& c, const Config& cfg, const std::vector<std::string>& names, bool training);

/// best.ckpt: the trainer's EMA (else model) weights in train.best_precision,
/// config, names, calibration; no optimizer, RNG or counters (model/checkpoint_slim.hpp).
void save_inference_checkpoint(Trainer& t, const std::string& path);

/// The config keys that hold file paths (data.dataset, model.cfg, model.weights, ...).
const std::vector<std::string>& path_keys();
/// Make the path keys of `cfg` absolute: each relative value is looked up
/// against `bases` in order and the first existing file wins; a value that
/// exists nowhere is left as it is (model.cfg may be a name under configs/models/).
/// Keys given as `key=value` in `overrides` are skipped (the command line
/// names paths relative to the working directory, resolved later).
void absolutize_paths(Config& cfg, const std::vector<std::string>& bases,
                      const std::vector<std::string>& overrides = {});

}  // namespace omnidist::engine
