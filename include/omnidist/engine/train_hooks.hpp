#pragma once
// The trainer's standard hooks: LR/momentum schedule with warmup, validation
// and fitness, results.csv, checkpoints (last/best, atomic) and early stop.
#include <memory>
#include <vector>

#include "omnidist/engine/hooks.hpp"

namespace omnidist::engine {

class Trainer;
/// Appends the default hooks in their order of execution.
void add_default_hooks(Trainer& t, std::vector<std::shared_ptr<HookBase>>& hooks);

}  // namespace omnidist::engine
