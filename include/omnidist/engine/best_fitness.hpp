#pragma once
// The best fitness of a run so far, its epoch and the epochs since it last
// improved: updated once per epoch (BestFitnessHook), read by checkpointing
// (best.ckpt when it improved) and early stopping (train.patience), saved in
// last.ckpt so that a resumed run keeps comparing against the same best.
#include <limits>
#include <string>

namespace omnidist::model {
struct Checkpoint;
}

namespace omnidist::engine {

class BestFitness {
 public:
  static constexpr double kNone = -1e300;  ///< fitness before any epoch

  /// Records epoch `epoch`'s fitness; a strictly greater value is the new
  /// best, and so is an equal one with a strictly lower validation loss
  /// (NaN: none). The tie matters where the metrics cannot move: a fine-tune
  /// that holds the detector (train.trainable=new) and trains only new rows
  /// would otherwise keep its first epoch as best.
  void update(int epoch, double fitness, double val_loss = std::numeric_limits<double>::quiet_NaN());
  /// The last update beat the best before it.
  bool improved() const { return improved_; }
  double fitness() const { return fitness_; }
  int epoch() const { return epoch_; }  ///< -1 before any improvement
  int epochs_without_improvement() const { return stale_epochs_; }

  double val_loss() const { return val_loss_; }  ///< the best epoch's validation loss (NaN: none)

  /// Scalars best_fitness, best_epoch, epochs_without_improvement, best_val_loss.
  void save(model::Checkpoint& c) const;
  /// From a training checkpoint. One that lacks some of the scalars loads
  /// what it has: no best_fitness = none yet; no patience count = the epochs
  /// after best_epoch up to the checkpoint's epoch.
  void load(const model::Checkpoint& c);

 private:
  double fitness_ = kNone;
  double val_loss_ = std::numeric_limits<double>::quiet_NaN();
  int epoch_ = -1, stale_epochs_ = 0;
  bool improved_ = false;
};

}  // namespace omnidist::engine
