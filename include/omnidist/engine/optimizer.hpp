#pragma once
// Optimizer with YOLOv7's three parameter groups: 0 = BatchNorm weights and
// implicit (ImplicitA/M) parameters, no decay; 1 = conv/linear weights, with
// decay; 2 = all biases, no decay.
#include <torch/torch.h>

#include <array>
#include <memory>
#include <string>

#include "omnidist/engine/schedule.hpp"

namespace omnidist {
class Config;
}

namespace omnidist::engine {


struct OptimizerOptions {
  std::string kind = "sgd";  ///< sgd (Nesterov) | adam | adamw
  double lr0 = 0.01, momentum = 0.937, weight_decay = 5e-4;

  /// train.optimizer; lr0 and momentum from the schedule; hyp.weight_decay
  /// scaled by batch·accumulate/nbs (YOLOv7: the decay per nominal batch).
  static OptimizerOptions from_config(const Config& cfg, const Schedule& schedule);
};

struct GroupCounts {
  size_t no_decay = 0, decay = 0, bias = 0;
};

/// Split a module's parameters into the three groups (by module type and name).
std::array<std::vector<torch::Tensor>, kParamGroups> parameter_groups(torch::nn::Module& m, GroupCounts* counts = nullptr);
std::unique_ptr<torch::optim::Optimizer> make_optimizer(torch::nn::Module& m, const OptimizerOptions& o);
/// Set lr of group j and the momentum (SGD momentum, Adam beta1) of all groups.
void set_lr_momentum(torch::optim::Optimizer& opt, const double lr[kParamGroups], double momentum);
double get_lr(torch::optim::Optimizer& opt, int group);

}  // namespace omnidist::engine
