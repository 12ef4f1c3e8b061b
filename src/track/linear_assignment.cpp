#include "omnidist/track/linear_assignment.hpp"

#include <algorithm>
#include <cmath>

#include "omnidist/core/error.hpp"

namespace omnidist::track {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Shortest augmenting paths on a dense n × m matrix of finite costs, n ≤ m:
/// each row in turn is added to the matching along the cheapest alternating
/// path (Dijkstra on reduced costs), then the potentials are raised so that
/// every reduced cost stays ≥ 0. Index 0 of the columns is the virtual start
/// of a path. Returns, per row, its column.
std::vector<int> solve_dense(const std::vector<double>& a, int n, int m) {
  std::vector<double> u(n + 1, 0.0), v(m + 1, 0.0), minv(m + 1);
  std::vector<int> row_of(m + 1, 0), way(m + 1, 0);  // row_of: 1-based row on column j, 0 = free
  std::vector<char> used(m + 1);
  for (int i = 1; i <= n; ++i) {
    row_of[0] = i;
    int j0 = 0;
    std::fill(minv.begin(), minv.end(), kInf);
    std::fill(used.begin(), used.end(), 0);
    do {
      used[j0] = 1;
      const int i0 = row_of[j0];
      const double* row = &a[static_cast<size_t>(i0 - 1) * m];
      double delta = kInf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const double reduced = row[j - 1] - u[i0] - v[j];
        if (reduced < minv[j]) {
          minv[j] = reduced;
          way[j] = j0;
        }
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (used[j]) {
          u[row_of[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (row_of[j0] != 0);
    do {  // flip the path's edges
      const int j1 = way[j0];
      row_of[j0] = row_of[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  std::vector<int> col_of(n, -1);
  for (int j = 1; j <= m; ++j)
    if (row_of[j] != 0) col_of[row_of[j] - 1] = j - 1;
  return col_of;
}

/// Solves with forbidden (non-finite) entries of `a` (n × m, any shape):
/// they are replaced by a cost F above k × the spread of the finite costs
/// (k = min(n, m)), so one more forbidden pair always costs more than any
/// choice among allowed ones, and are dropped from the answer afterwards.
/// Shifting every entry by the smallest finite cost changes no complete
/// assignment's ranking (each has k pairs) and keeps F small. Per row: column or -1.
std::vector<int> solve_with_forbidden(const std::vector<double>& a, int n, int m) {
  double lo = kInf, hi = -kInf;
  for (double c : a)
    if (std::isfinite(c)) {
      lo = std::min(lo, c);
      hi = std::max(hi, c);
    }
  std::vector<int> col_of(n, -1);
  if (lo == kInf) return col_of;  // nothing allowed
  const int k = std::min(n, m);
  const double forbidden = (k + 1.0) * (hi - lo + 1.0);
  const bool transpose = n > m;
  const int r = transpose ? m : n, c = transpose ? n : m;
  std::vector<double> dense(static_cast<size_t>(r) * c);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const double x = a[static_cast<size_t>(i) * m + j];
      dense[transpose ? static_cast<size_t>(j) * c + i : static_cast<size_t>(i) * c + j] =
          std::isfinite(x) ? x - lo : forbidden;
    }
  const std::vector<int> sol = solve_dense(dense, r, c);
  for (int s = 0; s < r; ++s) {
    const int i = transpose ? sol[s] : s, j = transpose ? s : sol[s];
    if (std::isfinite(a[static_cast<size_t>(i) * m + j])) col_of[i] = j;
  }
  return col_of;
}

}  // namespace

std::vector<int> linear_assignment(const std::vector<double>& cost, int rows, int cols, double cost_limit) {
  OD_CHECK(rows >= 0 && cols >= 0 && cost.size() == static_cast<size_t>(rows) * cols,
           "linear_assignment: a ", rows, " x ", cols, " matrix needs ", static_cast<long>(rows) * cols,
           " costs, got ", cost.size());
  OD_CHECK(!std::isnan(cost_limit), "linear_assignment: cost_limit is NaN");
  if (rows == 0 || cols == 0 || cost_limit == -kInf) return std::vector<int>(rows, -1);
  if (cost_limit == kInf) return solve_with_forbidden(cost, rows, cols);
  // lap.lapjv's extend_cost: every row may also take a dummy column and every
  // column a dummy row at cost_limit/2, dummies pair among themselves at 0.
  // A real pair costing ≥ cost_limit never beats leaving both unmatched, so it
  // is forbidden outright; a complete assignment then always exists.
  const int n = rows + cols;
  std::vector<double> ext(static_cast<size_t>(n) * n, 0.0);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      double& e = ext[static_cast<size_t>(i) * n + j];
      if (i < rows && j < cols) {
        const double c = cost[static_cast<size_t>(i) * cols + j];
        e = c < cost_limit ? c : kInf;  // NaN compares false: forbidden too
      } else if (i < rows || j < cols) {
        e = cost_limit / 2;
      }
    }
  std::vector<int> col_of = solve_with_forbidden(ext, n, n);
  col_of.resize(rows);
  for (int& j : col_of)
    if (j >= cols) j = -1;
  return col_of;
}

std::vector<int> max_score_assignment(const std::vector<double>& score, int rows, int cols, double min_score) {
  OD_CHECK(rows >= 0 && cols >= 0 && score.size() == static_cast<size_t>(rows) * cols,
           "max_score_assignment: a ", rows, " x ", cols, " matrix needs ", static_cast<long>(rows) * cols,
           " scores, got ", score.size());
  std::vector<double> cost(score.size());
  std::transform(score.begin(), score.end(), cost.begin(), [](double s) { return -s; });
  std::vector<int> col_of = linear_assignment(cost, rows, cols);
  for (int i = 0; i < rows; ++i)
    if (col_of[i] >= 0 && !(score[static_cast<size_t>(i) * cols + col_of[i]] > min_score)) col_of[i] = -1;
  return col_of;
}

}  // namespace omnidist::track
