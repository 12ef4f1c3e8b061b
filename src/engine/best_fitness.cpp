#include "omnidist/engine/best_fitness.hpp"

#include <algorithm>

#include "omnidist/model/checkpoint.hpp"

namespace omnidist::engine {

void BestFitness::update(int epoch, double fitness, double val_loss) {
  // NaN compares false: without a loss on either side only the fitness decides (YOLOv7's `fi > best_fitness`).
  improved_ = fitness > fitness_ || (fitness == fitness_ && val_loss < val_loss_);
  if (improved_) {
    fitness_ = fitness;
    val_loss_ = val_loss;
    epoch_ = epoch;
    stale_epochs_ = 0;
  } else {
    ++stale_epochs_;
  }
}

void BestFitness::save(model::Checkpoint& c) const {
  c.scalars["best_epoch"] = epoch_;
  c.scalars["epochs_without_improvement"] = stale_epochs_;
  c.scalars["best_fitness"] = fitness_;
  c.scalars["best_val_loss"] = val_loss_;
}

void BestFitness::load(const model::Checkpoint& c) {
  auto get = [&](const char* key, double otherwise) {
    auto it = c.scalars.find(key);
    return it == c.scalars.end() ? otherwise : it->second;
  };
  fitness_ = get("best_fitness", kNone);
  val_loss_ = get("best_val_loss", std::numeric_limits<double>::quiet_NaN());
  epoch_ = static_cast<int>(get("best_epoch", -1));
  // c.epoch is the next epoch to run: epochs best_epoch+1 .. c.epoch-1 did not improve.
  const double derived = epoch_ >= 0 ? std::max<double>(0, static_cast<double>(c.epoch) - 1 - epoch_) : 0;
  stale_epochs_ = static_cast<int>(get("epochs_without_improvement", derived));
  improved_ = false;
}

}  // namespace omnidist::engine
