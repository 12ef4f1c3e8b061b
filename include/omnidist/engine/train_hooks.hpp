#pragma once
// The trainer's hooks and their order (src/engine/train_hooks.cpp says what
// each reads and writes): LR/momentum schedule with warmup, the epoch's train
// losses, BN statistics sync (DDP), the health and rank checks, validation,
// timing, the best-fitness tracker, the terminal's epoch row, results.csv,
// checkpoints (best/last, atomic), results.png and early stop; then the
// user's hooks; then the run's outputs (engine/run_outputs.hpp). Each hook is
// built with its settings and keeps its own state.
#include <memory>
#include <vector>

#include "omnidist/engine/hooks.hpp"
#include "omnidist/engine/train_settings.hpp"

namespace omnidist::engine {

/// Every hook of a run in its order of execution, `user` (Trainer::register_hook's,
/// in their order) after the standard hooks and before the output hooks: a
/// user hook's after_epoch sees this epoch's metrics, its results.csv row,
/// last.ckpt and the early-stop decision, and what it puts into the metrics
/// reaches TensorBoard.
std::vector<std::shared_ptr<HookBase>> build_hooks(const TrainSettings& s,
                                                   const std::vector<std::shared_ptr<HookBase>>& user);

}  // namespace omnidist::engine
