#pragma once
// The file paths a config names, made absolute so that a run's saved
// config.yaml and checkpoints work from any working directory.
#include <string>
#include <vector>

#include "omnidist/core/config.hpp"

namespace omnidist::engine {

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
