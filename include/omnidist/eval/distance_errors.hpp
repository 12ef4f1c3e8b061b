#pragma once
// Distance errors over matched (detection, ground truth) pairs, overall and
// per distance bin (docs/metrics.md "Distance errors"). Plain C++, no torch.
//
//   abs_err    = mean |d̂ − d|                      (the paper's Abs.Err)
//   w_err      = Σ c·|d̂ − d|/d / Σ c  over d > 0   (the tables' W.Err, the forks' formula)
//   cw_abs_err = Σ c·|d̂ − d| / Σ c                 (the paper's equation)
// c = detection score, d = ground-truth distance (known, ≥ 0), d̂ = estimate
// (≥ 0; a pair without an estimate is not scored).
#include <limits>
#include <string>
#include <vector>

namespace omnidist::eval {

/// One matched pair, as written to per_image.csv.
struct MatchedPair {
  std::string image, group;
  int cls = 0;
  double score = 0, iou = 0;
  double d = -1;      ///< ground truth (m), -1 unknown
  double d_hat = -1;  ///< estimate (m), -1 none
  double scale = -1;  ///< the head's distance scale b (normalised units), -1 none
  bool scored() const { return d >= 0 && d_hat >= 0; }
};

struct DistanceErrors {
  static constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  long n_matched = 0;  ///< scored pairs (known d and d̂)
  long n_relative = 0; ///< of these, pairs with d > 0 (the w_err sum)
  long n_gt = 0;       ///< ground truths with a known distance in scope (set by the caller)
  double abs_err = nan, w_err = nan, cw_abs_err = nan;  ///< NaN when there is no pair
  double mean_d = nan, mean_d_hat = nan;                ///< of the scored pairs
};

/// Errors over the scored pairs of `pairs`.
DistanceErrors distance_errors(const std::vector<MatchedPair>& pairs);

/// Bin edges: `edges` when given (strictly increasing, ≥ 2 values), else
/// `n` equal bins from 0 to d_max. Error naming `eval.distance_bins` otherwise.
std::vector<double> resolve_distance_bins(const std::vector<double>& edges, double d_max, int n = 5);

/// The paper's bins for a dataset preset (dataset.yaml `info.preset`):
/// loaf 0–7.2–…–36 m (5 bins), ulm 0–4–8–12 m, boat 0–100–200–300 m; {} otherwise.
std::vector<double> paper_distance_bins(const std::string& preset);

/// Bin of distance d: bin i holds [e_i, e_{i+1}) — a value on an inner edge
/// goes to the upper bin — and the last bin also holds its upper edge;
/// -1 outside [e_0, e_last] (or when d is unknown).
int distance_bin(double d, const std::vector<double>& edges);

/// "0-7.2"-style label of bin i.
std::string bin_label(const std::vector<double>& edges, int i);

}  // namespace omnidist::eval
