#include "omnidist/eval/distance_errors.hpp"

#include <cmath>
#include <sstream>

#include "omnidist/core/error.hpp"

namespace omnidist::eval {

DistanceErrors distance_errors(const std::vector<MatchedPair>& pairs) {
  DistanceErrors e;
  double sum_abs = 0, sum_c = 0, sum_c_abs = 0, sum_c_rel = 0, sum_c_relw = 0, sum_d = 0, sum_dh = 0;
  for (const auto& p : pairs) {
    if (!p.scored()) continue;
    const double err = std::fabs(p.d_hat - p.d);
    ++e.n_matched;
    sum_abs += err;
    sum_c += p.score;
    sum_c_abs += p.score * err;
    sum_d += p.d;
    sum_dh += p.d_hat;
    if (p.d > 0) {
      ++e.n_relative;
      sum_c_rel += p.score * err / p.d;
      sum_c_relw += p.score;
    }
  }
  if (e.n_matched == 0) return e;
  e.abs_err = sum_abs / e.n_matched;
  e.mean_d = sum_d / e.n_matched;
  e.mean_d_hat = sum_dh / e.n_matched;
  if (sum_c > 0) e.cw_abs_err = sum_c_abs / sum_c;
  if (sum_c_relw > 0) e.w_err = sum_c_rel / sum_c_relw;
  return e;
}

std::vector<double> resolve_distance_bins(const std::vector<double>& edges, double d_max, int n) {
  if (edges.empty()) {
    if (!(d_max > 0)) throw ConfigError("eval.distance_bins", "no bins given and d_max is not positive");
    OD_CHECK(n >= 1, "resolve_distance_bins: n must be >= 1");
    std::vector<double> e(n + 1);
    for (int i = 0; i <= n; ++i) e[i] = d_max * i / n;
    return e;
  }
  if (edges.size() < 2) throw ConfigError("eval.distance_bins", "needs at least two edges (one bin)");
  for (size_t i = 0; i < edges.size(); ++i) {
    if (!std::isfinite(edges[i]) || edges[i] < 0)
      throw ConfigError("eval.distance_bins", "edges must be finite and >= 0");
    if (i > 0 && !(edges[i] > edges[i - 1]))
      throw ConfigError("eval.distance_bins", "edges must be strictly increasing");
  }
  return edges;
}

std::vector<double> paper_distance_bins(const std::string& preset) {
  if (preset == "loaf") return {0, 7.2, 14.4, 21.6, 28.8, 36};
  if (preset == "ulm") return {0, 4, 8, 12};
  if (preset == "boat") return {0, 100, 200, 300};
  return {};
}

int distance_bin(double d, const std::vector<double>& edges) {
  if (edges.size() < 2 || !(d >= 0) || d < edges.front() || d > edges.back()) return -1;
  const int nb = static_cast<int>(edges.size()) - 1;
  for (int i = 0; i < nb; ++i)
    if (d < edges[i + 1]) return i;
  return nb - 1;  // d == last edge
}

std::string bin_label(const std::vector<double>& edges, int i) {
  std::ostringstream os;
  os << edges.at(i) << "-" << edges.at(i + 1);
  return os.str();
}

}  // namespace omnidist::eval
