// The distance-uncertainty loss (loss/distance_nll.hpp): NLL values against
// the densities written out by hand, gradients against finite differences,
// and what each mode does to the mean's gradient.
#include "catch_torch.hpp"

#include <cmath>

#include "omnidist/core/error.hpp"
#include "omnidist/loss/distance_nll.hpp"

using namespace omnidist;
using loss::DistanceNllMode;
using model::DistanceUncertainty;

namespace {
torch::Tensor t1(std::vector<double> v) { return torch::tensor(v, torch::kDouble); }
}  // namespace

TEST_CASE("distance NLL: values against the hand-written densities", "[loss][nll]") {
  const auto y = t1({0.30, 0.10}), mu = t1({0.25, 0.40}), s = t1({std::log(0.05), std::log(0.2)});
  auto lap = loss::distance_nll(y, mu, s, DistanceUncertainty::kLaplace);
  // −log( exp(−|y−μ|/b) / (2b) )
  CHECK(lap[0].item<double>() == Approx(std::log(2 * 0.05) + 0.05 / 0.05));
  CHECK(lap[1].item<double>() == Approx(std::log(2 * 0.2) + 0.30 / 0.2));
  auto gau = loss::distance_nll(y, mu, s, DistanceUncertainty::kGaussian);
  // −log( exp(−(y−μ)²/2σ²) / (σ√(2π)) )
  CHECK(gau[0].item<double>() == Approx(0.5 * std::log(2 * M_PI) + std::log(0.05) + 0.0025 / (2 * 0.0025)));
  CHECK(gau[1].item<double>() == Approx(0.5 * std::log(2 * M_PI) + std::log(0.2) + 0.09 / (2 * 0.04)));
  CHECK_THROWS_AS(loss::distance_nll(y, mu, s, DistanceUncertainty::kNone), Error);
  CHECK(loss::parse_distance_nll_mode("beta") == DistanceNllMode::kBeta);
  CHECK_THROWS_WITH(loss::parse_distance_nll_mode("plain"), Catch::Contains("hyp.dist_nll"));
}

TEST_CASE("distance NLL: gradients match finite differences", "[loss][nll]") {
  const auto y = t1({0.30, 0.10, 0.70});
  for (auto fam : {DistanceUncertainty::kLaplace, DistanceUncertainty::kGaussian})
    for (auto mode : {DistanceNllMode::kDetached, DistanceNllMode::kBeta}) {
      auto mu = t1({0.22, 0.41, 0.65}).requires_grad_(true);
      auto s = t1({-3.0, -1.5, -2.2}).requires_grad_(true);
      loss::distance_uncertainty_loss(y, mu, s, fam, mode, 0.5).backward();
      // The detached mode's value is L1(μ) + NLL(stop_grad μ); its gradient in μ is the L1's, in s the NLL's.
      // β-NLL's weight is a constant in the derivative. Finite differences of each
      // partial objective with those constants held:
      auto objective = [&](const torch::Tensor& m, const torch::Tensor& ls, bool for_mu) {
        if (mode == DistanceNllMode::kDetached)
          return for_mu ? (m - y).abs().mean() : loss::distance_nll(y, mu.detach(), ls, fam).mean();
        const double p = fam == DistanceUncertainty::kGaussian ? 1.0 : 0.5;
        return (torch::exp(p * s.detach()) * loss::distance_nll(y, m, ls, fam)).mean();
      };
      const double h = 1e-6;
      for (int64_t i = 0; i < 3; ++i) {
        auto mp = mu.detach().clone(), mm = mu.detach().clone();
        mp[i] += h, mm[i] -= h;
        const double dmu = (objective(mp, s.detach(), true) - objective(mm, s.detach(), true)).item<double>() / (2 * h);
        CHECK(mu.grad()[i].item<double>() == Approx(dmu).epsilon(1e-5).margin(1e-8));
        auto sp = s.detach().clone(), sm = s.detach().clone();
        sp[i] += h, sm[i] -= h;
        const double ds = (objective(mu.detach(), sp, false) - objective(mu.detach(), sm, false)).item<double>() / (2 * h);
        CHECK(s.grad()[i].item<double>() == Approx(ds).epsilon(1e-5).margin(1e-8));
      }
    }
}

TEST_CASE("distance NLL: the mean's gradient is not scaled down by the variance", "[loss][nll]") {
  const auto y = t1({0.30, 0.10});
  const auto s = t1({std::log(0.01), std::log(0.5)});  // a confident and an unsure object
  // Detached: exactly the L1 term's gradient sign(μ − y)/n whatever b is.
  auto mu = t1({0.20, 0.30}).requires_grad_(true);
  loss::distance_uncertainty_loss(y, mu, s, DistanceUncertainty::kLaplace, DistanceNllMode::kDetached).backward();
  CHECK(mu.grad()[0].item<double>() == Approx(-0.5));
  CHECK(mu.grad()[1].item<double>() == Approx(0.5));
  // β = 1 Laplace: b·(1/b)·sign/n, the L1's gradient too.
  auto mu2 = t1({0.20, 0.30}).requires_grad_(true);
  loss::distance_uncertainty_loss(y, mu2, s, DistanceUncertainty::kLaplace, DistanceNllMode::kBeta, 1.0).backward();
  CHECK(mu2.grad()[0].item<double>() == Approx(-0.5));
  CHECK(mu2.grad()[1].item<double>() == Approx(0.5));
  // Plain NLL (β = 0) divides by b: the unsure object's mean would learn 50× slower.
  auto mu3 = t1({0.20, 0.30}).requires_grad_(true);
  loss::distance_uncertainty_loss(y, mu3, s, DistanceUncertainty::kLaplace, DistanceNllMode::kBeta, 0.0).backward();
  CHECK(mu3.grad()[0].item<double>() == Approx(-0.5 / 0.01));
  CHECK(mu3.grad()[1].item<double>() == Approx(0.5 / 0.5));
}
