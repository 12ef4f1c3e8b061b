#pragma once
// Exponential moving average of a model's parameters and buffers (YOLOv7's
// ModelEMA): ema = d·ema + (1−d)·model with d = decay·(1 − exp(−updates/tau)),
// so early updates follow the model closely.
#include <torch/torch.h>

#include <memory>

namespace omnidist::engine {

class ModelEma {
 public:
  /// `copy` must be a deep copy of the model (e.g. model->clone()).
  ModelEma(std::shared_ptr<torch::nn::Module> copy, double decay = 0.9999, double tau = 2000, long updates = 0);
  void update(const torch::nn::Module& model);
  double decay_at(long updates) const;
  long updates() const { return updates_; }
  void set_updates(long u) { updates_ = u; }
  std::shared_ptr<torch::nn::Module> module() const { return ema_; }

 private:
  std::shared_ptr<torch::nn::Module> ema_;
  double decay_, tau_;
  long updates_;
};

}  // namespace omnidist::engine
