#include "omnidist/eval/distance_interval.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <fmt/format.h>

#include "omnidist/core/error.hpp"

namespace omnidist::eval {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

// Per-element NLL of y with location mu and scale b (normalised units), and
// the maximum-likelihood scale of one b for every residual.
double laplace_nll(double y, double mu, double b) { return std::log(2.0 * b) + std::abs(y - mu) / b; }
double gaussian_nll(double y, double mu, double b) {
  const double r = std::abs(y - mu);
  return 0.5 * std::log(2.0 * M_PI) + std::log(b) + 0.5 * r * r / (b * b);
}
double laplace_scale(double s1, double, double n) { return s1 / n; }    // mean |r|
double gaussian_scale(double, double s2, double n) { return std::sqrt(s2 / n); }  // RMS

const IntervalFamily& family_or_throw(const std::string& name) {
  const IntervalFamily* f = find_interval_family(name);
  OD_CHECK(f, "distance intervals: unknown family '", name, "'");
  return *f;
}

void check_level(double level) {
  if (!(level > 0 && level < 1))
    throw ConfigError("eval.interval_level", fmt::format("an interval level must be in (0, 1), got {}", level));
}

// The stored table's entry at exactly `level` (a calibration stored without
// its scores): another level cannot be computed from it and is refused.
double table_lookup(const std::vector<double>& levels, const std::vector<double>& q, double level) {
  check_level(level);
  OD_CHECK(!levels.empty() && levels.size() == q.size(), "interval calibration has no quantile table");
  for (std::size_t i = 0; i < levels.size(); ++i)
    if (std::abs(levels[i] - level) < 1e-9) return q[i];
  throw ConfigError("eval.interval_level",
                    fmt::format("{} is not one of the levels this calibration stores (0.01, 0.02, ..., 0.99, 0.995; "
                                "it was written without its scores): use one of them, or calibrate again "
                                "(omnidist calibrate --weights ...) for any level",
                                level));
}

std::vector<double> quantile_table(const std::vector<double>& sorted) {
  std::vector<double> q;
  for (double l : IntervalCalibration::table_levels()) q.push_back(conformal_quantile(sorted, l));
  return q;
}

// lo ≤ d ≤ hi, width, interval score at miscoverage a.
struct Hit {
  bool covered;
  double width, score;
};
Hit score_interval(double d, double lo, double hi, double a) {
  double s = hi - lo;
  if (d < lo) s += 2.0 / a * (lo - d);
  if (d > hi) s += 2.0 / a * (d - hi);
  return {d >= lo && d <= hi, hi - lo, s};
}

// A pair the intervals score: a known distance, an estimate and a scale.
bool usable(const MatchedPair& p) { return p.scored() && p.scale > 0; }

IntervalScores scores_at(const std::vector<const MatchedPair*>& ps, const IntervalCalibration& cal, double level) {
  IntervalScores s;
  s.level = level;
  s.n = long(ps.size());
  s.calibrated = cal.calibrated_at(level);
  if (ps.empty() || !s.calibrated) return s;
  double cov = 0, w = 0, is = 0, ccov = 0, cw = 0, cis = 0;
  const double a = 1.0 - level;
  for (const MatchedPair* p : ps) {
    double lo, hi;
    cal.interval(p->d_hat, p->scale, level, lo, hi);
    const Hit h = score_interval(p->d, lo, hi, a);
    cov += h.covered, w += h.width, is += h.score;
    cal.constant_interval(p->d_hat, level, lo, hi);
    const Hit c = score_interval(p->d, lo, hi, a);
    ccov += c.covered, cw += c.width, cis += c.score;
  }
  const double n = double(ps.size());
  s.coverage = cov / n, s.width = w / n, s.interval_score = is / n;
  s.constant_coverage = ccov / n, s.constant_width = cw / n, s.constant_interval_score = cis / n;
  return s;
}

// Scores per bin of the true (or the estimated) distance.
template <class Nll>
std::vector<IntervalMetrics::Bin> bin_scores(const std::vector<const MatchedPair*>& ps, const IntervalCalibration& cal,
                                             const std::vector<double>& bins, double level, const Nll& nll_of,
                                             bool by_estimate) {
  std::vector<IntervalMetrics::Bin> out;
  for (int b = 0; b + 1 < int(bins.size()); ++b) {
    IntervalMetrics::Bin bin;
    bin.label = bin_label(bins, b);
    std::vector<const MatchedPair*> in;
    double s = 0;
    for (const MatchedPair* p : ps)
      if (distance_bin(by_estimate ? p->d_hat : p->d, bins) == b) in.push_back(p), s += nll_of(*p, p->scale);
    bin.n = long(in.size());
    if (!in.empty()) bin.nll = s / double(in.size());
    bin.scores = scores_at(in, cal, level);
    out.push_back(bin);
  }
  return out;
}

Json scores_json(const IntervalScores& s) {
  Json j;
  j["level"] = s.level;
  j["n"] = s.n;
  j["calibrated"] = s.calibrated;
  j["coverage"] = s.coverage;
  j["width"] = s.width;
  j["interval_score"] = s.interval_score;
  j["constant_coverage"] = s.constant_coverage;
  j["constant_width"] = s.constant_width;
  j["constant_interval_score"] = s.constant_interval_score;
  return j;
}
}  // namespace

const std::vector<IntervalFamily>& interval_families() {
  static const std::vector<IntervalFamily> t = {
      {"laplace", laplace_nll, laplace_scale},
      {"gaussian", gaussian_nll, gaussian_scale},
  };
  return t;
}

const IntervalFamily* find_interval_family(const std::string& name) {
  for (const auto& f : interval_families())
    if (name == f.name) return &f;
  return nullptr;
}

model::DistanceHeadOptions DistanceCoding::head() const {
  return model::DistanceHeadOptions().d_max(d_max).norm(log ? model::DistanceNorm::kLog : model::DistanceNorm::kLinear);
}
double DistanceCoding::normalize(double d) const { return model::normalize_distance(d, head()); }
double DistanceCoding::denormalize(double y) const { return model::denormalize_distance(y, head()); }
double DistanceCoding::dy_dd(double d) const {
  return log ? 1.0 / ((d + 1.0) * std::log(d_max + 1.0)) : 1.0 / d_max;
}

double conformal_quantile(const std::vector<double>& sorted, double level) {
  const std::size_t n = sorted.size();
  const double rank = std::ceil((double(n) + 1.0) * level - 1e-9);  // 1-based
  if (n == 0 || rank > double(n)) return kInf;
  return sorted[std::size_t(std::max(1.0, rank)) - 1];
}

const std::vector<double>& IntervalCalibration::table_levels() {
  static const std::vector<double> l = [] {
    std::vector<double> v;
    for (int i = 1; i <= 99; ++i) v.push_back(i / 100.0);
    v.push_back(0.995);
    return v;
  }();
  return l;
}

long min_calibration_pairs(double level) {
  check_level(level);
  // The smallest n with ceil((n + 1)·level) <= n, as conformal_quantile computes the rank.
  long n = std::max(1L, long(std::floor(level / (1.0 - level))));
  while (std::ceil((double(n) + 1.0) * level - 1e-9) > double(n)) ++n;
  return n;
}

double IntervalCalibration::exact_or_table(const std::vector<double>& sorted, const std::vector<double>& table,
                                           double level) const {
  check_level(level);
  return exact() ? conformal_quantile(sorted, level) : table_lookup(levels, table, level);
}

double IntervalCalibration::quantile(double level) const { return exact_or_table(scores, quantiles, level); }

bool IntervalCalibration::calibrated_at(double level) const { return std::isfinite(quantile(level)); }

std::string IntervalCalibration::uncalibrated_reason(double level) const {
  if (calibrated_at(level)) return "";
  return fmt::format("{} calibration pair{} {} too few for a {:g}% interval (it needs at least {})", n,
                     n == 1 ? "" : "s", n == 1 ? "is" : "are", 100 * level, min_calibration_pairs(level));
}

int IntervalCalibration::group_of(double mu_m) const {
  if (!grouped()) return -1;
  // The distance bins' rule (distance_bin), with an estimate outside the edges in the nearest end bin.
  const double lo = group_edges.front(), hi = group_edges.back();
  return distance_bin(std::min(std::max(mu_m, lo), hi), group_edges);
}

double IntervalCalibration::quantile(double level, double mu_m) const {
  const double overall = quantile(level);
  if (!grouped()) return overall;
  const std::size_t g = std::size_t(group_of(mu_m));
  const double q = exact_or_table(exact() ? group_scores[g] : std::vector<double>{}, group_quantiles[g], level);
  return std::isfinite(q) ? q : overall;
}
double IntervalCalibration::constant_quantile(double level) const {
  return exact_or_table(residuals, constant_quantiles, level);
}

void IntervalCalibration::interval(double mu_m, double b, double level, double& lo, double& hi) const {
  const double y = coding.normalize(mu_m), h = quantile(level, mu_m) * b;
  lo = std::isfinite(h) ? std::max(0.0, coding.denormalize(std::max(0.0, y - h))) : 0.0;
  hi = std::isfinite(h) ? coding.denormalize(y + h) : kInf;
}

void IntervalCalibration::constant_interval(double mu_m, double level, double& lo, double& hi) const {
  const double y = coding.normalize(mu_m), h = constant_quantile(level);
  lo = std::isfinite(h) ? std::max(0.0, coding.denormalize(std::max(0.0, y - h))) : 0.0;
  hi = std::isfinite(h) ? coding.denormalize(y + h) : kInf;
}

Json IntervalCalibration::to_json() const {
  Json j;
  j["format"] = "omnidist-distance-calibration-v1";
  j["family"] = family;
  j["d_max"] = coding.d_max;
  j["dist_norm"] = coding.log ? "log" : "linear";
  j["n"] = n;
  j["levels"] = levels;
  // The writer (core/json_io.hpp) stores +inf, a level that needs more pairs, as null.
  j["quantiles"] = quantiles;
  j["constant_scale"] = constant_scale;
  j["constant_quantiles"] = constant_quantiles;
  // The scores themselves: the exact conformal quantile at any level.
  if (exact()) j["scores"] = scores, j["residuals"] = residuals;
  if (grouped()) {
    Json g;
    g["by"] = "predicted_distance";
    g["edges"] = group_edges;
    g["n"] = group_n;
    g["quantiles"] = group_quantiles;
    if (exact()) g["scores"] = group_scores;
    j["groups"] = g;
  }
  return j;
}

IntervalCalibration IntervalCalibration::from_json(const Json& j, const std::string& source) {
  auto fail = [&](const std::string& what) -> IntervalCalibration {
    throw InputError(source, 0, "distance calibration: " + what);
  };
  if (!j.is_object() || j.value("format", "") != "omnidist-distance-calibration-v1")
    return fail("not an omnidist-distance-calibration-v1 object");
  IntervalCalibration c;
  try {
    c.family = j.at("family").get<std::string>();
    c.coding.d_max = j.at("d_max").get<double>();
    c.coding.log = j.at("dist_norm").get<std::string>() == "log";
    c.n = j.at("n").get<long>();
    c.levels = j.at("levels").get<std::vector<double>>();
    auto read = [](const Json& a) {
      std::vector<double> v;
      for (const auto& x : a) v.push_back(x.is_null() ? kInf : x.get<double>());
      return v;
    };
    c.quantiles = read(j.at("quantiles"));
    c.constant_quantiles = read(j.at("constant_quantiles"));
    c.constant_scale = j.at("constant_scale").is_null() ? nan : j.at("constant_scale").get<double>();
    if (j.contains("groups")) {
      const Json& g = j.at("groups");
      c.group_edges = g.at("edges").get<std::vector<double>>();
      c.group_n = g.at("n").get<std::vector<long>>();
      for (const auto& q : g.at("quantiles")) c.group_quantiles.push_back(read(q));
      if (g.contains("scores")) c.group_scores = g.at("scores").get<std::vector<std::vector<double>>>();
    }
    if (j.contains("scores")) {
      c.scores = j.at("scores").get<std::vector<double>>();
      c.residuals = j.at("residuals").get<std::vector<double>>();
    }
  } catch (const Json::exception& e) {
    return fail(e.what());
  }
  if (!find_interval_family(c.family)) return fail("unknown family '" + c.family + "'");
  if (c.levels.size() != c.quantiles.size() || c.levels.size() != c.constant_quantiles.size() || c.levels.empty())
    return fail("levels and quantiles differ in length");
  if (!(c.coding.d_max > 0)) return fail("d_max must be > 0");
  if (j.contains("groups")) {
    if (c.group_edges.size() < 2 || !std::is_sorted(c.group_edges.begin(), c.group_edges.end()))
      return fail("groups.edges must hold at least 2 ascending edges");
    if (c.group_quantiles.size() + 1 != c.group_edges.size() || c.group_n.size() != c.group_quantiles.size())
      return fail("groups: one n and one quantile table per bin of groups.edges");
    for (const auto& q : c.group_quantiles)
      if (q.size() != c.levels.size()) return fail("groups.quantiles and levels differ in length");
  }
  if (!c.scores.empty()) {
    auto sorted = [](const std::vector<double>& v) { return std::is_sorted(v.begin(), v.end()); };
    if (long(c.scores.size()) != c.n || c.residuals.size() != c.scores.size() || !sorted(c.scores) ||
        !sorted(c.residuals))
      return fail("scores and residuals must hold n ascending values each");
    long in_groups = 0;
    bool ascending = true;
    for (const auto& g : c.group_scores) in_groups += long(g.size()), ascending = ascending && sorted(g);
    if (c.grouped() && (c.group_scores.size() != c.group_quantiles.size() || in_groups != c.n || !ascending))
      return fail("groups.scores: one ascending list per bin, n scores in all");
  }
  return c;
}

IntervalCalibration calibrate_intervals(const std::vector<MatchedPair>& pairs, const std::string& family,
                                        const DistanceCoding& coding, const std::vector<double>& group_edges) {
  const IntervalFamily& fam = family_or_throw(family);
  OD_CHECK(group_edges.empty() || (group_edges.size() >= 2 && std::is_sorted(group_edges.begin(), group_edges.end())),
           "calibrate_intervals: group edges must be at least 2 ascending values");
  IntervalCalibration c;
  c.group_edges = group_edges;
  c.group_quantiles.resize(group_edges.empty() ? 0 : group_edges.size() - 1);
  std::vector<double> scores, residuals;
  std::vector<std::vector<double>> group_scores(c.group_quantiles.size());
  for (const auto& p : pairs) {
    if (!usable(p)) continue;
    const double r = std::abs(coding.normalize(p.d) - coding.normalize(p.d_hat));
    scores.push_back(r / p.scale);
    residuals.push_back(r);
    if (c.grouped()) group_scores[std::size_t(c.group_of(p.d_hat))].push_back(r / p.scale);
  }
  OD_CHECK(!scores.empty(), "calibrate_intervals: no matched pair with a known distance and a predicted scale");
  c.family = family;
  c.coding = coding;
  c.n = long(scores.size());
  c.levels = IntervalCalibration::table_levels();
  double s1 = 0, s2 = 0;
  for (double r : residuals) s1 += r, s2 += r * r;
  const double n = double(residuals.size());
  // The MLE of one scale; floored so that a perfect calibration set keeps a usable density.
  c.constant_scale = std::max(1e-6, fam.ml_scale(s1, s2, n));
  std::sort(scores.begin(), scores.end());
  std::sort(residuals.begin(), residuals.end());
  c.quantiles = quantile_table(scores);
  c.constant_quantiles = quantile_table(residuals);
  for (std::size_t k = 0; k < group_scores.size(); ++k) {
    std::sort(group_scores[k].begin(), group_scores[k].end());
    c.group_n.push_back(long(group_scores[k].size()));
    c.group_quantiles[k] = quantile_table(group_scores[k]);
  }
  c.scores = std::move(scores);
  c.residuals = std::move(residuals);
  c.group_scores = std::move(group_scores);
  return c;
}

std::string group_summary(const IntervalCalibration& cal, double level) {
  std::string out;
  for (std::size_t k = 0; k < cal.group_quantiles.size(); ++k) {
    const double q = cal.exact() ? conformal_quantile(cal.group_scores[k], level)
                                 : table_lookup(cal.levels, cal.group_quantiles[k], level);
    char qs[32] = "the overall";  // too few pairs in the group for the level
    if (std::isfinite(q)) std::snprintf(qs, sizeof qs, "%.3f", q);
    out += (k ? "; " : "") + bin_label(cal.group_edges, int(k)) + " m: " + std::to_string(cal.group_n[k]) +
           " pairs, q " + qs;
  }
  return out;
}

IntervalMetrics interval_metrics(const std::vector<MatchedPair>& pairs, const IntervalCalibration& cal,
                                 const std::vector<double>& bins, double level) {
  IntervalMetrics m;
  m.level = level;
  m.calibration_groups = cal.group_edges;
  std::vector<const MatchedPair*> ps;
  for (const auto& p : pairs)
    if (usable(p)) ps.push_back(&p);
  m.n = long(ps.size());
  if (ps.empty()) return m;
  const IntervalFamily& fam = family_or_throw(cal.family);
  auto nll_of = [&](const MatchedPair& p, double b) {
    const auto& c = cal.coding;
    return fam.nll(c.normalize(p.d), c.normalize(p.d_hat), b) - std::log(c.dy_dd(p.d));
  };
  double nll = 0, nllc = 0;
  for (const MatchedPair* p : ps) nll += nll_of(*p, p->scale), nllc += nll_of(*p, cal.constant_scale);
  m.nll = nll / double(ps.size());
  m.nll_constant = nllc / double(ps.size());
  std::vector<double> levels{0.5, 0.8, 0.9, 0.95};
  if (std::find_if(levels.begin(), levels.end(), [&](double l) { return std::abs(l - level) < 1e-9; }) == levels.end())
    levels.push_back(level);
  std::sort(levels.begin(), levels.end());
  for (double l : levels) m.at_levels.push_back(scores_at(ps, cal, l));
  for (int k = 1; k <= 19; ++k) {
    m.nominal.push_back(k / 20.0);
    m.empirical.push_back(scores_at(ps, cal, k / 20.0).coverage);
  }
  m.per_bin = bin_scores(ps, cal, bins, level, nll_of, /*by_estimate=*/false);
  m.per_predicted_bin = bin_scores(ps, cal, bins, level, nll_of, /*by_estimate=*/true);
  return m;
}

Json interval_metrics_json(const IntervalMetrics& m) {
  Json j;
  j["n"] = m.n;
  j["level"] = m.level;
  j["nll"] = m.nll;
  j["nll_constant"] = m.nll_constant;
  j["calibration_groups"] = m.calibration_groups;
  Json at = Json::array();
  for (const auto& s : m.at_levels) at.push_back(scores_json(s));
  j["at_levels"] = at;
  auto bins_json = [](const std::vector<IntervalMetrics::Bin>& bins) {
    Json a = Json::array();
    for (const auto& b : bins) {
      Json o = scores_json(b.scores);
      o["label"] = b.label;
      o["nll"] = b.nll;
      a.push_back(o);
    }
    return a;
  };
  j["per_bin"] = bins_json(m.per_bin);
  j["per_predicted_bin"] = bins_json(m.per_predicted_bin);
  Json rel = Json::array();
  for (std::size_t i = 0; i < m.nominal.size(); ++i) rel.push_back(Json::array({m.nominal[i], m.empirical[i]}));
  j["reliability"] = rel;
  return j;
}

}  // namespace omnidist::eval
