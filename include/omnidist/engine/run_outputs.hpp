#pragma once
// What a training run leaves for its user besides checkpoints and
// results.csv (docs/training.md "Run folder"): the per-epoch table on the
// terminal, TensorBoard events, train_batchN.jpg, labels.jpg, the final
// validation plots (confusion matrix, P/R/F1/PR curves, distance plots) and
// an end-of-run summary. Hooks appended after the standard ones.
#include <memory>
#include <string>
#include <vector>

#include "omnidist/engine/hooks.hpp"

namespace omnidist::engine {

class Trainer;
void add_output_hooks(Trainer& t, std::vector<std::shared_ptr<HookBase>>& hooks);

/// <project>/<name>, or — when that folder exists and is not empty, and
/// neither `exist_ok` nor `resume` is set — the first free <name>2, <name>3, …
/// (YOLO's increment_path). Returns the folder and sets `name` to its name.
std::string resolve_run_dir(const std::string& project, std::string& name, bool exist_ok, bool resume);

/// Removes the temporary files of interrupted atomic writes in `dir`
/// (<file>.tmp.<pid>, <file>.tmp); call it only under the run-folder lock.
void remove_stale_temp_files(const std::string& dir);

}  // namespace omnidist::engine
