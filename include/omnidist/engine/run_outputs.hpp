#pragma once
// What a training run leaves for its user besides checkpoints, results.csv
// and the terminal's epoch rows (docs/training.md "Run folder"): TensorBoard
// events, train_batchN.jpg, labels.jpg, the final validation plots (confusion
// matrix, P/R/F1/PR curves, distance plots) and an end-of-run summary; the
// run folder's name and its stale temporary files.
#include <memory>
#include <string>
#include <vector>

#include "omnidist/engine/hooks.hpp"

namespace omnidist::engine {

/// labels.jpg and train_batch0..2.jpg (the first batches trained, after
/// augmentation) when `plots`.
std::shared_ptr<HookBase> make_train_batch_hook(bool plots);
/// Every metric of each epoch as a TensorBoard scalar, and the run's pictures
/// as images when they are (re)drawn, when `enabled`.
std::shared_ptr<HookBase> make_tensorboard_hook(bool enabled);
/// After the last epoch: the final validation's plots (when `plots`, titled
/// `run_name`) and the summary of what the run left where.
std::shared_ptr<HookBase> make_final_outputs_hook(bool plots, std::string run_name);

/// <project>/<name>, or — when that folder exists and is not empty, and
/// neither `exist_ok` nor `resume` is set — the first free <name>2, <name>3, …
/// (YOLO's increment_path). Returns the folder and sets `name` to its name.
std::string resolve_run_dir(const std::string& project, std::string& name, bool exist_ok, bool resume);

/// Removes the temporary files of interrupted atomic writes in `dir`
/// (<file>.tmp.<pid>, <file>.tmp); call it only under the run-folder lock.
void remove_stale_temp_files(const std::string& dir);

}  // namespace omnidist::engine
