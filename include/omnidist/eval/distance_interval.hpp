#pragma once
// Calibrated distance intervals from a head that predicts the distance's scale
// (model.distance_uncertainty): split-conformal calibration on the validation
// split, intervals at any nominal level, and their scores (NLL, coverage,
// width, interval score), overall and per distance bin. Plain C++, no torch.
// Definitions in docs/metrics.md "Distance intervals".
//
//   auto cal = calibrate_intervals(val_report.pairs, "laplace", {d_max, /*log=*/false});
//   // or one quantile table per bin of the predicted distance (Mondrian):
//   auto by_bin = calibrate_intervals(val_report.pairs, "laplace", {d_max, false}, {0, 4, 8, 12});
//   double lo, hi;
//   cal.interval(/*mu=*/5.2, /*b=*/0.004, /*level=*/0.9, lo, hi);   // metres
//   auto m = interval_metrics(test_report.pairs, cal, bins, 0.9);
#include <limits>
#include <string>
#include <vector>

#include "omnidist/core/json_io.hpp"
#include "omnidist/eval/distance_errors.hpp"
#include "omnidist/model/head_options.hpp"

namespace omnidist::eval {

/// The model's distance normalisation: y = d/d_max, or log(d+1)/log(d_max+1)
/// (model::normalize_distance of the head with this d_max and norm).
struct DistanceCoding {
  double d_max = 100;
  bool log = false;
  model::DistanceHeadOptions head() const;
  double normalize(double d) const;
  double denormalize(double y) const;
  /// dy/dd at d: the density of d is the density of y times this.
  double dy_dd(double d) const;
};

/// A family of distance intervals: the distribution of the normalised distance
/// about the head's μ with its scale b (model.distance_uncertainty). The
/// families are rows of interval_families(); a calibration names its family
/// and everything that depends on it looks the row up once.
struct IntervalFamily {
  const char* name;  ///< model.distance_uncertainty's value: laplace | gaussian
  /// −log density of y under the family at location mu, scale b.
  double (*nll)(double y, double mu, double b);
  /// The maximum-likelihood single scale of n residuals r from s1 = Σ|r| and s2 = Σr².
  double (*ml_scale)(double s1, double s2, double n);
};
/// Every family, one row each: to add one, add its row (src/eval/distance_interval.cpp)
/// and its model.distance_uncertainty value (model/anchor_layout.hpp).
const std::vector<IntervalFamily>& interval_families();
/// The row named `name`, or nullptr.
const IntervalFamily* find_interval_family(const std::string& name);

/// The split-conformal quantile of `sorted` (ascending) scores at `level`: the
/// ⌈(n + 1)·level⌉-th smallest, +inf when that rank exceeds n (Lei et al.
/// 2018): a new exchangeable score is ≤ it with probability ≥ level.
double conformal_quantile(const std::vector<double>& sorted, double level);

/// The fewest calibration pairs that give a finite split-conformal quantile at
/// `level`: ⌈(n + 1)·level⌉ ≤ n, i.e. n ≥ level / (1 − level) (9 at 0.9).
long min_calibration_pairs(double level);

/// What a checkpoint stores to turn (μ, b) into an interval. The sorted
/// calibration scores are stored with it, so the quantile at any level is the
/// exact conformal one; a calibration stored with only the table (an older
/// checkpoint) gives exactly its table levels and refuses others.
struct IntervalCalibration {
  static constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  std::string family = "laplace";  ///< the head's: laplace | gaussian
  DistanceCoding coding;
  long n = 0;                       ///< calibration pairs
  std::vector<double> levels;       ///< kLevels(): 0.01, 0.02, ..., 0.99, 0.995
  std::vector<double> quantiles;    ///< conformal quantile of |y − μ|/b at each level
  std::vector<double> scores;       ///< the n calibration scores |y − μ|/b, ascending (empty: table only)
  /// The constant-width baseline: the family's maximum-likelihood scale of
  /// one b for every object (Laplace: mean |y − μ|; Normal: RMS), and the
  /// conformal quantiles of |y − μ| for its intervals.
  double constant_scale = nan;
  std::vector<double> constant_quantiles;
  std::vector<double> residuals;    ///< the n residuals |y − μ|, ascending (empty: table only)
  /// Mondrian groups (eval.interval_groups: distance): bins of the predicted
  /// distance μ (metres, ascending edges; μ below the first edge falls in the
  /// first bin, at or above the last in the last), each with the conformal
  /// quantiles of its own calibration pairs. Empty: one group, `quantiles`.
  std::vector<double> group_edges;
  std::vector<long> group_n;                         ///< calibration pairs per group
  std::vector<std::vector<double>> group_quantiles;  ///< per group, at `levels`
  std::vector<std::vector<double>> group_scores;     ///< per group, its scores ascending (empty: table only)

  bool valid() const { return n > 0 && quantiles.size() == levels.size(); }
  bool grouped() const { return !group_quantiles.empty(); }
  /// Whether the scores are stored (any level exact), not only the table.
  bool exact() const { return n > 0 && long(scores.size()) == n; }
  /// The group of a predicted distance (metres); -1 when not grouped.
  int group_of(double mu_m) const;
  /// Score quantile at `level` ∈ (0, 1): the exact conformal quantile of the
  /// stored scores; +inf when the calibration has too few pairs for the level
  /// (no finite interval holds it: the outputs say "uncalibrated").
  /// ConfigError naming eval.interval_level outside (0, 1), or for a level
  /// off the table of a calibration stored without its scores.
  double quantile(double level) const;
  /// Whether `level` has a finite interval (enough calibration pairs).
  bool calibrated_at(double level) const;
  /// "" when calibrated at `level`, else why not, e.g. "7 calibration pairs
  /// are too few for a 90% interval (it needs at least 9)".
  std::string uncalibrated_reason(double level) const;
  /// The quantile for an object predicted at `mu_m`: its group's where that is
  /// finite, else (too few pairs in the group for the level, or not grouped)
  /// the overall one.
  double quantile(double level, double mu_m) const;
  double constant_quantile(double level) const;
  /// Central interval in metres: y(μ) ∓ q·b mapped back (lower end ≥ 0 m),
  /// q = quantile(level, mu_m); [0, +inf] where not calibrated_at(level).
  void interval(double mu_m, double b, double level, double& lo, double& hi) const;
  /// The same with the constant-width baseline.
  void constant_interval(double mu_m, double level, double& lo, double& hi) const;

  Json to_json() const;
  /// omnidist::InputError naming `source` for a malformed object.
  static IntervalCalibration from_json(const Json& j, const std::string& source);
  static const std::vector<double>& table_levels();

 private:
  double exact_or_table(const std::vector<double>& sorted, const std::vector<double>& table, double level) const;
};

/// Calibrates on the scored pairs of `pairs` that carry a scale (b > 0); with
/// `group_edges` (metres, ≥ 2 ascending) also per bin of the predicted
/// distance. omnidist::Error when no pair carries a scale.
IntervalCalibration calibrate_intervals(const std::vector<MatchedPair>& pairs, const std::string& family,
                                        const DistanceCoding& coding, const std::vector<double>& group_edges = {});

/// One line per group of a grouped calibration at `level`, e.g.
/// "0-4 m: 18 pairs, q 2.310; 4-8 m: ..." ("" when not grouped).
std::string group_summary(const IntervalCalibration& cal, double level);

/// Scores of intervals at one nominal level.
struct IntervalScores {
  static constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  double level = 0;
  long n = 0;
  double coverage = nan;        ///< share of pairs with lo ≤ d ≤ hi
  double width = nan;           ///< mean hi − lo (m)
  double interval_score = nan;  ///< Gneiting & Raftery 2007: width + (2/α)·miss, α = 1 − level (m)
  double constant_coverage = nan, constant_width = nan, constant_interval_score = nan;  ///< the baseline's
  /// False when the calibration has too few pairs for this level: no interval,
  /// the scores stay NaN (metrics.json: "calibrated": false, nulls).
  bool calibrated = true;
};

struct IntervalMetrics {
  static constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  long n = 0;            ///< scored pairs with a scale
  double level = 0.9;    ///< the level of `per_bin` (eval.interval_level)
  std::vector<double> calibration_groups;  ///< the calibration's group edges (m); empty: one quantile table
  double nll = nan;      ///< mean −log p(d) in metres (log-density of the true distance)
  double nll_constant = nan;  ///< the same with the constant-width baseline
  std::vector<IntervalScores> at_levels;  ///< 0.5, 0.8, 0.9, 0.95 (and `level` if another)
  struct Bin {
    std::string label;
    long n = 0;
    double nll = nan;
    IntervalScores scores;  ///< at `level`
  };
  std::vector<Bin> per_bin;            ///< by the true distance, as the distance errors
  std::vector<Bin> per_predicted_bin;  ///< the same bins by the predicted distance: what a user of μ sees
  /// Reliability: empirical coverage at nominal 0.05, 0.10, ..., 0.95.
  std::vector<double> nominal, empirical;
};

/// The scores of `cal`'s intervals on the scored pairs of `pairs` with a scale.
IntervalMetrics interval_metrics(const std::vector<MatchedPair>& pairs, const IntervalCalibration& cal,
                                 const std::vector<double>& bins, double level = 0.9);
Json interval_metrics_json(const IntervalMetrics& m);

}  // namespace omnidist::eval
