#pragma once
// Detectron2-style hooks: the training loop itself is a few lines; schedule,
// EMA, validation, checkpoints, logging and early stopping are hooks called
// at fixed points. Adding a feature adds a hook, not a branch in the loop.
namespace omnidist::engine {

class Trainer;

class HookBase {
 public:
  virtual ~HookBase() = default;
  virtual void before_train(Trainer&) {}
  virtual void before_epoch(Trainer&) {}
  virtual void before_step(Trainer&) {}
  virtual void after_step(Trainer&) {}   ///< after the optimizer step (or accumulation)
  virtual void after_epoch(Trainer&) {}
  virtual void after_train(Trainer&) {}
};

}  // namespace omnidist::engine
