// Calibrated distance intervals (eval/distance_interval.hpp): the conformal
// quantile on constructed scores, coverage on synthetic residuals of known
// scale, NLL against the closed form, the metres mapping, the JSON round trip.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>

#include "omnidist/core/error.hpp"
#include "omnidist/eval/distance_interval.hpp"

using namespace omnidist;
using namespace omnidist::eval;

namespace {

// n pairs with true distance d and an estimate off by a Laplace (or Normal)
// residual of scale b_i (normalised units), b_i varying over two decades: a
// head that knows its scale.
std::vector<MatchedPair> synthetic_pairs(int n, unsigned seed, bool gaussian, const DistanceCoding& c) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<MatchedPair> out;
  for (int i = 0; i < n; ++i) {
    const double b = 0.002 * std::pow(100.0, u(g));
    double r;
    if (gaussian) {
      r = std::normal_distribution<double>(0, b)(g);
    } else {
      const double e = -std::log(1 - u(g));
      r = (u(g) < 0.5 ? -1 : 1) * b * e;
    }
    MatchedPair p;
    p.d = 5 + 40 * u(g);
    p.d_hat = c.denormalize(c.normalize(p.d) + r);
    p.scale = b;
    if (p.d_hat < 0) continue;
    out.push_back(p);
  }
  return out;
}

}  // namespace

TEST_CASE("conformal quantile: the ceil((n+1) level)-th smallest score", "[eval][interval]") {
  const std::vector<double> s{1, 2, 3, 4, 5, 6, 7, 8, 9};  // n = 9
  CHECK(conformal_quantile(s, 0.5) == 5);   // ceil(10·0.5) = 5
  CHECK(conformal_quantile(s, 0.8) == 8);   // ceil(8) = 8
  CHECK(conformal_quantile(s, 0.85) == 9);  // ceil(8.5) = 9
  CHECK(conformal_quantile(s, 0.9) == 9);   // ceil(9) = 9
  CHECK(std::isinf(conformal_quantile(s, 0.95)));  // rank 10 > n: no finite interval holds 95 %
  CHECK(conformal_quantile(s, 0.05) == 1);  // ceil(0.5) = 1
  CHECK(std::isinf(conformal_quantile({}, 0.5)));
}

TEST_CASE("distance intervals: coverage holds on residuals of known scale", "[eval][interval]") {
  for (const bool gaussian : {false, true})
    for (const bool log : {false, true}) {
      DYNAMIC_SECTION((gaussian ? "gaussian" : "laplace") << (log ? " log" : " linear")) {
        const DistanceCoding c{60.0, log};
        const auto val = synthetic_pairs(3000, 1, gaussian, c), test = synthetic_pairs(3000, 2, gaussian, c);
        const auto cal = calibrate_intervals(val, gaussian ? "gaussian" : "laplace", c);
        CHECK(cal.n == long(val.size()));
        // The score |r|/b follows the unit family: its quantile is known in closed form.
        const double q90 = gaussian ? 1.6448536 : -std::log(1 - 0.9);  // |N(0,1)| or Exp(1)
        CHECK(cal.quantile(0.9) == Approx(q90).epsilon(0.06));
        const auto m = interval_metrics(test, cal, {0, 20, 45}, 0.9);
        REQUIRE(m.at_levels.size() == 4);
        for (const auto& s : m.at_levels) {
          INFO("level " << s.level << " coverage " << s.coverage);
          CHECK(std::abs(s.coverage - s.level) < 0.03);
          // The one-width baseline covers too (conformal), but wider on average than adaptive intervals
          CHECK(std::abs(s.constant_coverage - s.level) < 0.03);
          CHECK(s.interval_score < s.constant_interval_score);
        }
        for (const auto& b : m.per_bin) CHECK(std::abs(b.scores.coverage - 0.9) < 0.05);
        CHECK(m.nll < m.nll_constant);  // knowing each object's scale is worth likelihood
        REQUIRE(m.nominal.size() == 19);
        for (std::size_t i = 0; i < m.nominal.size(); ++i) CHECK(std::abs(m.empirical[i] - m.nominal[i]) < 0.035);
      }
    }
}

TEST_CASE("distance intervals: NLL in metres and the interval by hand", "[eval][interval]") {
  const DistanceCoding lin{100.0, false};
  MatchedPair p;
  p.d = 10, p.d_hat = 12, p.scale = 0.01;  // y = 0.10, μ = 0.12, b = 0.01 (1 m)
  const std::vector<MatchedPair> one{p};
  IntervalCalibration cal = calibrate_intervals(one, "laplace", lin);
  CHECK(cal.constant_scale == Approx(0.02));  // mean |y − μ|
  const auto m = interval_metrics(one, cal, {}, 0.9);
  // Laplace in metres: b_m = 1 m, |r| = 2 m → log(2·1) + 2.
  CHECK(m.nll == Approx(std::log(2.0) + 2.0));
  CHECK(m.nll_constant == Approx(std::log(2.0 * 2.0) + 1.0));
  // With a hand-set score quantile of 1.5 (a table without its scores): 12 ∓ 1.5 m; the interval score adds the miss.
  std::fill(cal.quantiles.begin(), cal.quantiles.end(), 1.5);
  cal.scores.clear(), cal.residuals.clear();
  double lo, hi;
  cal.interval(12, 0.01, 0.8, lo, hi);
  CHECK(lo == Approx(10.5));
  CHECK(hi == Approx(13.5));
  const auto s = interval_metrics(one, cal, {}, 0.8).at_levels[1];  // 0.8
  REQUIRE(s.level == Approx(0.8));
  CHECK(s.coverage == 0);
  CHECK(s.width == Approx(3.0));
  CHECK(s.interval_score == Approx(3.0 + 2.0 / 0.2 * 0.5));
  // Log normalisation: the interval is the image of y ∓ q·b, not symmetric in metres.
  const DistanceCoding lg{100.0, true};
  IntervalCalibration cl = cal;
  cl.coding = lg;
  cl.interval(12, 0.01, 0.8, lo, hi);
  const double y = std::log(13.0) / std::log(101.0);
  CHECK(lo == Approx(std::exp((y - 0.015) * std::log(101.0)) - 1));
  CHECK(hi == Approx(std::exp((y + 0.015) * std::log(101.0)) - 1));
  CHECK(hi - 12 > 12 - lo);
  // Near 0 m the lower end stops at 0.
  cal.interval(0.5, 0.01, 0.8, lo, hi);
  CHECK(lo == 0);
  CHECK(hi == Approx(2.0));
}

TEST_CASE("distance intervals: calibration JSON round trip and errors", "[eval][interval]") {
  const DistanceCoding c{40.0, true};
  const auto cal = calibrate_intervals(synthetic_pairs(50, 3, false, c), "laplace", c);
  const auto back = IntervalCalibration::from_json(parse_json(dump_json(cal.to_json())), "x.ckpt");
  CHECK(back.family == "laplace");
  CHECK(back.coding.log);
  CHECK(back.coding.d_max == 40.0);
  CHECK(back.n == cal.n);
  REQUIRE(back.quantiles.size() == cal.quantiles.size());
  for (std::size_t i = 0; i < cal.quantiles.size(); ++i) {
    if (std::isinf(cal.quantiles[i])) CHECK(std::isinf(back.quantiles[i]));  // 50 pairs: no finite 99.5 %
    else CHECK(back.quantiles[i] == Approx(cal.quantiles[i]).epsilon(1e-8));
  }
  CHECK(std::isinf(cal.quantile(0.995)));
  CHECK(back.quantile(0.905) == Approx(cal.quantile(0.905)).epsilon(1e-8));  // the scores travel with it
  CHECK_THROWS_AS(cal.quantile(1.0), Error);
  Json bad = cal.to_json();
  bad["family"] = "cauchy";
  CHECK_THROWS_WITH(IntervalCalibration::from_json(bad, "x.ckpt"), Catch::Contains("x.ckpt") && Catch::Contains("cauchy"));
  CHECK_THROWS_AS(IntervalCalibration::from_json(Json::object(), "x.ckpt"), InputError);
  CHECK_THROWS_AS(calibrate_intervals({MatchedPair{}}, "laplace", c), Error);
}

namespace {

// Pairs whose head under-states its scale near the camera: 30 % of objects
// at 3–7 m, whose residual is Laplace with scale 3·b, the rest at 13–40 m
// with scale b; b = 0.005 (0.3 m) is reported for every object (d_max 60,
// linear). The gap keeps the estimates on their side of 10 m. One quantile
// for all over-covers far and under-covers near; one per predicted-distance
// bin holds in each.
std::vector<MatchedPair> near_overconfident_pairs(int n, unsigned seed, const DistanceCoding& c) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<MatchedPair> out;
  while (int(out.size()) < n) {
    MatchedPair p;
    const bool near = u(g) < 0.3;
    p.d = near ? 3 + 4 * u(g) : 13 + 27 * u(g);
    p.scale = 0.005;
    const double b = near ? 3 * p.scale : p.scale;
    const double r = (u(g) < 0.5 ? -1 : 1) * b * -std::log(1 - u(g));
    p.d_hat = c.denormalize(c.normalize(p.d) + r);
    if (p.d_hat >= 0) out.push_back(p);
  }
  return out;
}

// Coverage of `cal`'s intervals at `level` on the pairs whose estimate falls in `group`.
double group_coverage(const std::vector<MatchedPair>& ps, const IntervalCalibration& cal, int group, double level) {
  double hit = 0, n = 0;
  for (const auto& p : ps) {
    if (cal.group_of(p.d_hat) != group) continue;
    double lo, hi;
    cal.interval(p.d_hat, p.scale, level, lo, hi);
    hit += p.d >= lo && p.d <= hi, n += 1;
  }
  return hit / n;
}

}  // namespace

TEST_CASE("distance intervals: per-bin (Mondrian) calibration holds coverage bin by bin", "[eval][interval]") {
  const DistanceCoding c{60.0, false};
  const auto val = near_overconfident_pairs(4000, 5, c), test = near_overconfident_pairs(4000, 6, c);
  const std::vector<double> edges{0, 10, 60};  // d_max: every estimate inside
  const auto marginal = calibrate_intervals(val, "laplace", c);
  const auto grouped = calibrate_intervals(val, "laplace", c, edges);
  REQUIRE(grouped.grouped());
  CHECK_FALSE(marginal.grouped());
  REQUIRE(grouped.group_n.size() == 2);
  CHECK(grouped.group_n[0] + grouped.group_n[1] == grouped.n);
  // Score |r|/b is Exp(1)·3 near and Exp(1) far: 90 % quantiles 3·ln 10 and ln 10.
  CHECK(grouped.quantile(0.9, 5.0) == Approx(3 * std::log(10.0)).epsilon(0.08));
  CHECK(grouped.quantile(0.9, 25.0) == Approx(std::log(10.0)).epsilon(0.08));
  CHECK(grouped.quantile(0.9) == marginal.quantile(0.9));  // the overall table is the marginal one
  // Marginal: the mixture's 90 % quantile (≈ 3.8) covers 1 − e^(−3.8/3) ≈ 72 % near, ≈ 98 % far.
  const IntervalCalibration& mg = grouped;  // its groups, to split the test pairs alike
  auto marginal_in = [&](int k) {
    double hit = 0, n = 0;
    for (const auto& p : test) {
      if (mg.group_of(p.d_hat) != k) continue;
      double lo, hi;
      marginal.interval(p.d_hat, p.scale, 0.9, lo, hi);
      hit += p.d >= lo && p.d <= hi, n += 1;
    }
    return hit / n;
  };
  CHECK(marginal_in(0) < 0.8);
  CHECK(marginal_in(1) > 0.95);
  for (int k : {0, 1})
    for (double level : {0.5, 0.8, 0.9, 0.95}) {
      INFO("group " << k << " level " << level);
      CHECK(std::abs(group_coverage(test, grouped, k, level) - level) < 0.03);
    }
  const auto m = interval_metrics(test, grouped, edges, 0.9);
  CHECK(std::abs(m.at_levels[2].coverage - 0.9) < 0.03);
  CHECK(interval_metrics_json(m).at("calibration_groups").get<std::vector<double>>() == edges);
  // Bins of the estimate are the calibration's groups: there the per-bin calibration holds, the marginal not.
  const auto mm = interval_metrics(test, marginal, edges, 0.9);
  REQUIRE(m.per_predicted_bin.size() == 2);
  for (int k : {0, 1}) {
    CHECK(m.per_predicted_bin[k].scores.coverage == Approx(group_coverage(test, grouped, k, 0.9)));
    CHECK(mm.per_predicted_bin[k].scores.coverage == Approx(marginal_in(k)));
  }
  CHECK(m.per_predicted_bin[0].n + m.per_predicted_bin[1].n == m.n);
  const Json mj = interval_metrics_json(mm);
  CHECK(mj.at("calibration_groups").empty());
  CHECK(mj.at("per_predicted_bin").at(0).at("coverage").get<double>() == Approx(marginal_in(0)));
  for (const auto& b : m.per_bin) CHECK(std::abs(b.scores.coverage - 0.9) < 0.04);  // true-distance bins: a little spill
  CHECK(group_summary(grouped, 0.9).find("0-10 m: ") == 0);
  CHECK(group_summary(marginal, 0.9).empty());
}

TEST_CASE("distance intervals: groups by predicted distance, the overall quantile where a group is too small", "[eval][interval]") {
  const DistanceCoding c{12.0, false};
  IntervalCalibration none;
  CHECK(none.group_of(3.0) == -1);
  // 40 pairs predicted at 6 m with score 1, 5 at 10 m with score 4 (b = 0.01, |r| in normalised units).
  std::vector<MatchedPair> ps;
  for (int i = 0; i < 45; ++i) {
    MatchedPair p;
    p.scale = 0.01;
    p.d_hat = i < 40 ? 6.0 : 10.0;
    p.d = p.d_hat + (i < 40 ? 1.0 : 4.0) * 0.01 * 12.0;
    ps.push_back(p);
  }
  const auto cal = calibrate_intervals(ps, "laplace", c, {0, 4, 8, 12});
  REQUIRE(cal.group_n == std::vector<long>{0, 40, 5});
  CHECK(cal.group_of(-1) == 0);
  CHECK(cal.group_of(3.9) == 0);
  CHECK(cal.group_of(4.0) == 1);  // an inner edge belongs to the upper bin, as in the distance bins
  CHECK(cal.group_of(8.0) == 2);
  CHECK(cal.group_of(12.0) == 2);
  CHECK(cal.group_of(50.0) == 2);  // above the last edge: the last bin
  CHECK(cal.quantile(0.9, 6.0) == Approx(1.0));
  CHECK(cal.quantile(0.5, 10.0) == Approx(4.0));  // rank ⌈6·0.5⌉ = 3 of 5
  // 90 % needs rank ⌈6·0.9⌉ = 6 > 5 pairs: the overall quantile (rank 42 of 45 → 4).
  CHECK(std::isinf(cal.group_quantiles[2][89]));  // levels[89] = 0.90
  CHECK(cal.quantile(0.9, 10.0) == cal.quantile(0.9));
  CHECK(cal.quantile(0.9, 2.0) == cal.quantile(0.9));  // an empty group
  double lo, hi;
  cal.interval(6.0, 0.01, 0.9, lo, hi);
  CHECK(lo == Approx(6.0 - 0.12));
  CHECK(hi == Approx(6.0 + 0.12));
  // JSON: the groups round-trip, an old file without them reads as ungrouped, a short table is an error.
  const auto back = IntervalCalibration::from_json(parse_json(dump_json(cal.to_json())), "g.ckpt");
  CHECK(back.group_edges == cal.group_edges);
  CHECK(back.group_n == cal.group_n);
  REQUIRE(back.group_quantiles.size() == 3);
  CHECK(std::isinf(back.group_quantiles[0][50]));
  CHECK(back.quantile(0.9, 6.0) == Approx(1.0));
  CHECK(back.quantile(0.9, 10.0) == back.quantile(0.9));
  Json old = cal.to_json();
  old.erase("groups");
  CHECK_FALSE(IntervalCalibration::from_json(old, "g.ckpt").grouped());
  Json bad = cal.to_json();
  bad["groups"]["quantiles"].erase(2);
  CHECK_THROWS_WITH(IntervalCalibration::from_json(bad, "g.ckpt"), Catch::Contains("g.ckpt") && Catch::Contains("groups"));
  CHECK_THROWS_AS(calibrate_intervals(ps, "laplace", c, {5}), Error);
}

namespace {

// The calibration scores |y - mu| / b of `ps`, ascending: the independent truth.
std::vector<double> sorted_scores(const std::vector<MatchedPair>& ps, const DistanceCoding& c) {
  std::vector<double> s;
  for (const auto& p : ps)
    if (p.scored() && p.scale > 0) s.push_back(std::abs(c.normalize(p.d) - c.normalize(p.d_hat)) / p.scale);
  std::sort(s.begin(), s.end());
  return s;
}

}  // namespace

TEST_CASE("distance intervals: any level is the exact conformal quantile, none interpolated", "[eval][interval]") {
  const DistanceCoding c{40.0, false};
  const auto ps = synthetic_pairs(2000, 11, false, c);
  const auto cal = calibrate_intervals(ps, "laplace", c);
  const auto s = sorted_scores(ps, c);
  REQUIRE(long(s.size()) == cal.n);
  // Between table levels and above the last one: the ⌈(n + 1)·level⌉-th smallest score itself.
  for (double level : {0.905, 0.9137, 0.997, 0.999, 0.5}) {
    INFO("level " << level);
    const std::size_t rank = std::size_t(std::ceil((double(s.size()) + 1) * level - 1e-9));
    CHECK(cal.quantile(level) == s[rank - 1]);
  }
  CHECK(cal.quantile(0.999) > cal.quantile(0.995));  // not the 0.995 quantile under another label
  // The same after a round trip through the checkpoint's JSON.
  const auto back = IntervalCalibration::from_json(parse_json(dump_json(cal.to_json())), "x.ckpt");
  CHECK(back.quantile(0.9137) == Approx(cal.quantile(0.9137)).epsilon(1e-8));
}

TEST_CASE("distance intervals: too few calibration pairs for a level give no interval, said so", "[eval][interval]") {
  CHECK(min_calibration_pairs(0.9) == 9);    // ⌈10·0.9⌉ = 9 ≤ 9; with 8: ⌈8.1⌉ = 9 > 8
  CHECK(min_calibration_pairs(0.95) == 19);
  CHECK(min_calibration_pairs(0.5) == 1);
  CHECK(min_calibration_pairs(0.999) == 999);
  const DistanceCoding c{40.0, false};
  auto ps = synthetic_pairs(7, 5, false, c);
  REQUIRE(ps.size() == 7);
  const auto cal = calibrate_intervals(ps, "laplace", c);
  CHECK_FALSE(cal.calibrated_at(0.9));
  CHECK(cal.calibrated_at(0.8));  // ⌈8·0.8⌉ = 7 ≤ 7
  CHECK_THAT(cal.uncalibrated_reason(0.9), Catch::Contains("7 calibration pairs") && Catch::Contains("at least 9"));
  CHECK(cal.uncalibrated_reason(0.8).empty());
  // Scored, the level says it is uncalibrated: no coverage, no width, not an infinite one.
  const auto m = interval_metrics(ps, cal, {0, 20, 40}, 0.9);
  bool seen = false;
  for (const auto& s : m.at_levels) {
    if (std::abs(s.level - 0.9) > 1e-9) continue;
    seen = true;
    CHECK_FALSE(s.calibrated);
    CHECK(std::isnan(s.coverage));
    CHECK(std::isnan(s.width));
  }
  CHECK(seen);
  const Json j = interval_metrics_json(m);
  bool json_seen = false;
  for (const auto& s : j.at("at_levels"))
    if (std::abs(s.at("level").get<double>() - 0.9) < 1e-9) {
      json_seen = true;
      CHECK(s.at("calibrated") == false);
    } else if (std::abs(s.at("level").get<double>() - 0.5) < 1e-9) {
      CHECK(s.at("calibrated") == true);
    }
  CHECK(json_seen);
}

TEST_CASE("distance intervals: a calibration stored without its scores gives its table levels and refuses others",
          "[eval][interval]") {
  const DistanceCoding c{40.0, false};
  const auto ps = synthetic_pairs(400, 7, false, c);
  const auto cal = calibrate_intervals(ps, "laplace", c);
  Json old = cal.to_json();
  old.erase("scores");
  old.erase("residuals");
  const auto table = IntervalCalibration::from_json(old, "old.ckpt");
  CHECK_FALSE(table.exact());
  CHECK(table.quantile(0.9) == Approx(cal.quantile(0.9)).epsilon(1e-8));
  CHECK(table.quantile(0.95) == Approx(cal.quantile(0.95)).epsilon(1e-8));
  CHECK_THROWS_WITH(table.quantile(0.905), Catch::Contains("eval.interval_level") && Catch::Contains("0.905"));
  CHECK_THROWS_WITH(table.quantile(0.999), Catch::Contains("eval.interval_level"));
  CHECK_THROWS_AS(table.quantile(0.999), ConfigError);
  Json bad = cal.to_json();
  bad["scores"] = std::vector<double>{3, 2, 1};
  CHECK_THROWS_WITH(IntervalCalibration::from_json(bad, "x.ckpt"), Catch::Contains("scores"));
}
