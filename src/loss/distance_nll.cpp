#include "omnidist/loss/distance_nll.hpp"

#include <torch/torch.h>

#include <cmath>

#include "omnidist/core/error.hpp"

namespace omnidist::loss {

DistanceNllMode parse_distance_nll_mode(const std::string& s) {
  if (s == "detached") return DistanceNllMode::kDetached;
  if (s == "beta") return DistanceNllMode::kBeta;
  throw ConfigError("hyp.dist_nll", "must be 'detached' or 'beta', got '" + s + "'");
}

at::Tensor distance_nll(const at::Tensor& y, const at::Tensor& mu, const at::Tensor& log_b,
                        model::DistanceUncertainty family) {
  const auto r = y - mu;
  switch (family) {
    case model::DistanceUncertainty::kLaplace: return std::log(2.0) + log_b + r.abs() * torch::exp(-log_b);
    case model::DistanceUncertainty::kGaussian:
      return 0.5 * std::log(2.0 * M_PI) + log_b + 0.5 * r.pow(2) * torch::exp(-2.0 * log_b);
    default: throw Error("distance_nll: the head predicts no distance scale");
  }
}

at::Tensor distance_uncertainty_loss(const at::Tensor& y, const at::Tensor& mu, const at::Tensor& log_b,
                                     model::DistanceUncertainty family, DistanceNllMode mode, double beta) {
  if (mode == DistanceNllMode::kDetached)
    return (mu - y).abs().mean() + distance_nll(y, mu.detach(), log_b, family).mean();
  // b^β (Laplace) or σ^(2β) (Normal), not differentiated: the weight only rescales each element's gradient.
  const double power = family == model::DistanceUncertainty::kGaussian ? 2.0 * beta : beta;
  const auto w = torch::exp(power * log_b.detach());
  return (w * distance_nll(y, mu, log_b, family)).mean();
}

}  // namespace omnidist::loss
