#include "omnidist/engine/grad_scaler.hpp"

#include <cmath>

#include "omnidist/core/error.hpp"

namespace omnidist::engine {

GradScaler::GradScaler(bool enabled, double init_scale, double growth_factor, double backoff_factor,
                       int growth_interval)
    : enabled_(enabled), scale_(init_scale), growth_(growth_factor), backoff_(backoff_factor),
      interval_(growth_interval) {
  OD_CHECK(init_scale > 0 && growth_factor > 1 && backoff_factor > 0 && backoff_factor < 1 && growth_interval > 0,
           "GradScaler: bad settings");
}

bool GradScaler::unscale(const std::vector<torch::Tensor>& params) const {
  if (!enabled_) return true;
  torch::NoGradGuard ng;
  std::vector<torch::Tensor> grads;
  for (const auto& p : params)
    if (p.grad().defined()) grads.push_back(p.grad());
  if (grads.empty()) return true;
  for (auto& g : grads) g.mul_(1.0 / scale_);
  // One reduction for all: a sum is non-finite iff some element is.
  auto total = torch::zeros({}, grads.front().options().dtype(torch::kFloat));
  for (auto& g : grads) total += g.sum().to(torch::kFloat);
  return std::isfinite(total.item<double>());
}

void GradScaler::update(bool grads_finite) {
  if (!enabled_) return;
  if (!grads_finite) {
    scale_ *= backoff_;
    good_steps_ = 0;
  } else if (++good_steps_ >= interval_) {
    scale_ *= growth_;
    good_steps_ = 0;
  }
}

}  // namespace omnidist::engine
