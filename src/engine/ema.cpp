#include "omnidist/engine/ema.hpp"

#include <cmath>

#include "omnidist/core/error.hpp"

namespace omnidist::engine {

ModelEma::ModelEma(std::shared_ptr<torch::nn::Module> copy, double decay, double tau, long updates)
    : ema_(std::move(copy)), decay_(decay), tau_(tau), updates_(updates) {
  ema_->eval();
  for (auto& p : ema_->parameters()) p.set_requires_grad(false);
}

double ModelEma::decay_at(long u) const { return decay_ * (1 - std::exp(-double(u) / tau_)); }

void ModelEma::update(const torch::nn::Module& model) {
  torch::NoGradGuard ng;
  ++updates_;
  const double d = decay_at(updates_);
  auto src_p = model.named_parameters(true);
  auto src_b = model.named_buffers(true);
  auto blend = [&](torch::OrderedDict<std::string, torch::Tensor> dst,
                   const torch::OrderedDict<std::string, torch::Tensor>& src) {
    for (auto& item : dst) {
      auto* s = src.find(item.key());
      OD_CHECK(s != nullptr, "EMA: model has no tensor '", item.key(), "'");
      auto& v = item.value();
      if (!v.is_floating_point()) {
        v.copy_(*s);
        continue;
      }
      v.mul_(d).add_(s->detach(), 1 - d);
    }
  };
  blend(ema_->named_parameters(true), src_p);
  blend(ema_->named_buffers(true), src_b);
}

}  // namespace omnidist::engine
