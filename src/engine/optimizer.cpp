#include "omnidist/engine/optimizer.hpp"

#include <set>

#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/engine/schedule.hpp"

namespace omnidist::engine {

OptimizerOptions OptimizerOptions::from_config(const Config& cfg, const Schedule& schedule) {
  const ScheduleOptions& so = schedule.options();
  OptimizerOptions oo;
  oo.kind = cfg.get<std::string>("train.optimizer");
  oo.lr0 = so.lr0;
  oo.momentum = so.momentum;
  oo.weight_decay = cfg.get<double>("hyp.weight_decay") * so.batch * schedule.accumulate() / so.nbs;
  return oo;
}

std::array<std::vector<torch::Tensor>, kParamGroups> parameter_groups(torch::nn::Module& m, GroupCounts* counts) {
  std::set<const void*> bn_params;
  for (auto& item : m.named_modules("", /*include_self=*/false)) {
    auto* mod = item.value().get();
    if (dynamic_cast<torch::nn::BatchNorm2dImpl*>(mod) || dynamic_cast<torch::nn::BatchNorm1dImpl*>(mod))
      for (auto& p : mod->parameters(false)) bn_params.insert(p.unsafeGetTensorImpl());
  }
  std::array<std::vector<torch::Tensor>, kParamGroups> g;
  for (auto& item : m.named_parameters(true)) {
    const auto& name = item.key();
    auto& p = item.value();
    if (!p.requires_grad()) continue;
    const bool is_bias = name.size() >= 5 && name.compare(name.size() - 5, 5, ".bias") == 0;
    const bool implicit = name.find("implicit") != std::string::npos;
    if (bn_params.count(p.unsafeGetTensorImpl()) && !is_bias)
      g[0].push_back(p);
    else if (is_bias)
      g[2].push_back(p);
    else if (implicit)
      g[0].push_back(p);
    else
      g[1].push_back(p);
  }
  if (counts) *counts = {g[0].size(), g[1].size(), g[2].size()};
  return g;
}

std::unique_ptr<torch::optim::Optimizer> make_optimizer(torch::nn::Module& m, const OptimizerOptions& o) {
  auto g = parameter_groups(m);
  std::vector<torch::optim::OptimizerParamGroup> groups;
  if (o.kind == "sgd") {
    for (int j = 0; j < kParamGroups; ++j) {
      auto opts = std::make_unique<torch::optim::SGDOptions>(o.lr0);
      opts->momentum(o.momentum).nesterov(true).weight_decay(j == 1 ? o.weight_decay : 0.0);
      groups.emplace_back(g[j], std::move(opts));
    }
    return std::make_unique<torch::optim::SGD>(groups, torch::optim::SGDOptions(o.lr0));
  }
  if (o.kind == "adam") {
    for (int j = 0; j < kParamGroups; ++j) {
      auto opts = std::make_unique<torch::optim::AdamOptions>(o.lr0);
      opts->betas({o.momentum, 0.999}).weight_decay(j == 1 ? o.weight_decay : 0.0);
      groups.emplace_back(g[j], std::move(opts));
    }
    return std::make_unique<torch::optim::Adam>(groups, torch::optim::AdamOptions(o.lr0));
  }
  if (o.kind == "adamw") {
    for (int j = 0; j < kParamGroups; ++j) {
      auto opts = std::make_unique<torch::optim::AdamWOptions>(o.lr0);
      opts->betas({o.momentum, 0.999}).weight_decay(j == 1 ? o.weight_decay : 0.0);
      groups.emplace_back(g[j], std::move(opts));
    }
    return std::make_unique<torch::optim::AdamW>(groups, torch::optim::AdamWOptions(o.lr0));
  }
  throw ConfigError("train.optimizer", "unknown optimizer '" + o.kind + "' (sgd|adam|adamw)");
}

void set_lr_momentum(torch::optim::Optimizer& opt, const double lr[kParamGroups], double momentum) {
  auto& groups = opt.param_groups();
  for (size_t j = 0; j < groups.size(); ++j) {
    auto& o = groups[j].options();
    o.set_lr(lr[std::min<size_t>(j, 2)]);
    if (auto* s = dynamic_cast<torch::optim::SGDOptions*>(&o)) s->momentum(momentum);
    if (auto* a = dynamic_cast<torch::optim::AdamOptions*>(&o))
      a->betas({momentum, std::get<1>(a->betas())});
    if (auto* w = dynamic_cast<torch::optim::AdamWOptions*>(&o))
      w->betas({momentum, std::get<1>(w->betas())});
  }
}

double get_lr(torch::optim::Optimizer& opt, int group) { return opt.param_groups().at(group).options().get_lr(); }

}  // namespace omnidist::engine
