#pragma once
// The distance term of a head that also predicts the distance's scale
// (model.distance_uncertainty): the negative log-likelihood of the normalised
// target y under Laplace(μ, b) or Normal(μ, σ = b), b = exp(s), s bounded
// (model/anchor_layout.hpp). Formulas and the choice of mode in docs/training.md
// "Distance uncertainty".
//
//   auto l = distance_uncertainty_loss(y, mu, log_b, DistanceUncertainty::kLaplace,
//                                      DistanceNllMode::kDetached);
#include <ATen/core/Tensor.h>

#include <string>

#include "omnidist/model/anchor_layout.hpp"

namespace omnidist::loss {

/// How the mean's gradient is kept at the L1 term's strength.
enum class DistanceNllMode {
  /// L1(μ, y) + NLL(y; stop_grad(μ), b): the mean trains exactly as without
  /// the head; the scale learns from the NLL alone.
  kDetached,
  /// β-NLL (Seitzer et al. 2022): stop_grad(b)^β · NLL(y; μ, b) for Laplace,
  /// stop_grad(σ)^(2β) · NLL for Normal; β = 1 gives the mean L1's (Laplace)
  /// or the squared error's (Normal) gradient.
  kBeta,
};

/// "detached" | "beta" (omnidist::ConfigError naming hyp.dist_nll otherwise).
DistanceNllMode parse_distance_nll_mode(const std::string& s);

/// Per-element NLL of y (normalised units) under `family` with location mu and
/// log-scale log_b; family kNone is an error.
///   Laplace: log 2 + s + |y − μ| / b        Normal: ½ log 2π + s + (y − μ)² / (2 b²)
at::Tensor distance_nll(const at::Tensor& y, const at::Tensor& mu, const at::Tensor& log_b,
                        model::DistanceUncertainty family);

/// The mean distance term over the elements (before the λ_dist gain).
at::Tensor distance_uncertainty_loss(const at::Tensor& y, const at::Tensor& mu, const at::Tensor& log_b,
                                     model::DistanceUncertainty family, DistanceNllMode mode, double beta = 0.5);

}  // namespace omnidist::loss
