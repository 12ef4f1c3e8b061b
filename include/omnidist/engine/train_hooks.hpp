#pragma once
// The trainer's standard hooks, one job each (src/engine/train_hooks.cpp
// says what each reads and writes): LR/momentum schedule with warmup, the
// epoch's train losses, BN statistics sync (DDP), validation, timing, the
// best-fitness tracker, the terminal's epoch row, results.csv, checkpoints
// (best/last, atomic), results.png and early stop.
#include <memory>
#include <vector>

#include "omnidist/engine/hooks.hpp"

namespace omnidist::engine {

class Trainer;
/// Appends the default hooks in their order of execution.
void add_default_hooks(Trainer& t, std::vector<std::shared_ptr<HookBase>>& hooks);

}  // namespace omnidist::engine
