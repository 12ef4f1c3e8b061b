#pragma once
// Inference-only ("slim") checkpoints: what eval, detect and export need and
// nothing else. best.ckpt is one; last.ckpt keeps the full training state.
//
//   Checkpoint full = load_checkpoint("runs/x/last.ckpt");
//   save_checkpoint("best.ckpt", inference_checkpoint(full, /*fp16=*/false));
//
// Kept: the weights (the EMA's when there is one) in fp32 or fp16, the
// resolved config, epoch, strings (class names, calibration text, ...) and
// the scalars best_fitness / best_epoch. Dropped: the raw model next to an
// EMA, optimizer state, RNG state and the other trainer counters.
#include <string>
#include <vector>

#include "omnidist/model/checkpoint.hpp"

namespace omnidist::model {

/// Checkpoint::strings keys written by the trainer and read by eval/detect/export.
inline constexpr const char* kKindKey = "checkpoint_kind";   ///< "training" or "inference"
inline constexpr const char* kNamesKey = "names";            ///< class names, one per line
inline constexpr const char* kCalibrationKey = "calibration";            ///< calibration file text
inline constexpr const char* kCalibrationFileKey = "calibration_file";   ///< where it was read from

Checkpoint inference_checkpoint(const Checkpoint& full, bool fp16);
/// True for a checkpoint made by inference_checkpoint (no optimizer / EMA / trainer state).
bool is_inference_checkpoint(const Checkpoint& c);

std::string join_names(const std::vector<std::string>& names);
/// Empty when the checkpoint stores none (written before names were stored).
std::vector<std::string> checkpoint_names(const Checkpoint& c);

}  // namespace omnidist::model
