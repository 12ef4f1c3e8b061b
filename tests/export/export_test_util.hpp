#pragma once
// Shared by the ONNX export tests: model config paths, non-trivial weights,
// and the element-wise relative difference they are judged by.
#include <torch/torch.h>

#include <string>

namespace omnidist::test {

inline std::string model_cfg(const std::string& name) {
  return std::string(OMNIDIST_SOURCE_DIR) + "/configs/models/" + name;
}

// Non-trivial BN statistics, ImplicitA/M and head weights, so that fusing
// and the decode are exercised (fresh BN layers are identities).
inline void randomize(torch::nn::Module& m) {
  torch::NoGradGuard ng;
  for (auto& sub : m.modules(/*include_self=*/true)) {
    if (auto* bn = sub->as<torch::nn::BatchNorm2dImpl>()) {
      bn->running_mean.uniform_(-0.2, 0.2);
      bn->running_var.uniform_(0.5, 2.0);
      bn->weight.uniform_(0.5, 1.5);
      bn->bias.uniform_(-0.2, 0.2);
    }
  }
  for (auto& kv : m.named_parameters())
    if (kv.key().find("implicit") != std::string::npos) kv.value().add_(torch::randn_like(kv.value()) * 0.1);
}

// max |a − b| / max(|b|, floor), per element.
inline double max_rel(const torch::Tensor& a, const torch::Tensor& b, double floor = 1e-2) {
  return ((a - b).abs() / b.abs().clamp_min(floor)).max().item<double>();
}

}  // namespace omnidist::test
