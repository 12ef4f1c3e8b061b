// The linear assignment against exhaustive search, and the cost-limit and
// score-threshold rules on hand-made matrices.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "omnidist/track/linear_assignment.hpp"

using namespace omnidist::track;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Best {
  int pairs = -1;
  double cost = kInf;
};

/// Every complete assignment of the smaller side (rows → distinct columns or,
/// when rows > cols, some rows left out): the most finite pairs, then the
/// least cost over them.
void search_complete(const std::vector<double>& c, int rows, int cols, int r, std::vector<char>& used, int free_rows,
                     int pairs, double cost, Best& best) {
  if (r == rows) {
    if (pairs > best.pairs || (pairs == best.pairs && cost < best.cost - 1e-9)) best = {pairs, cost};
    return;
  }
  if (free_rows > 0) search_complete(c, rows, cols, r + 1, used, free_rows - 1, pairs, cost, best);
  for (int j = 0; j < cols; ++j) {
    if (used[j]) continue;
    used[j] = 1;
    const double x = c[r * cols + j];
    if (std::isfinite(x))
      search_complete(c, rows, cols, r + 1, used, free_rows, pairs + 1, cost + x, best);
    else
      search_complete(c, rows, cols, r + 1, used, free_rows, pairs, cost, best);
    used[j] = 0;
  }
}

/// Every partial assignment with only pairs of cost < limit, each unmatched
/// row and column costing limit / 2: the least total.
double search_limited(const std::vector<double>& c, int rows, int cols, double limit, int r, std::vector<char>& used,
                      double cost) {
  if (r == rows) {
    const long free_cols = std::count(used.begin(), used.end(), 0);
    return cost + free_cols * limit / 2;
  }
  double best = search_limited(c, rows, cols, limit, r + 1, used, cost + limit / 2);
  for (int j = 0; j < cols; ++j) {
    const double x = c[r * cols + j];
    if (used[j] || !(x < limit)) continue;
    used[j] = 1;
    best = std::min(best, search_limited(c, rows, cols, limit, r + 1, used, cost + x));
    used[j] = 0;
  }
  return best;
}

/// Columns distinct, and the pairs' total.
double check_and_total(const std::vector<int>& a, const std::vector<double>& c, int rows, int cols, int* pairs) {
  REQUIRE(a.size() == static_cast<size_t>(rows));
  std::vector<char> seen(cols, 0);
  double total = 0;
  *pairs = 0;
  for (int i = 0; i < rows; ++i) {
    if (a[i] < 0) continue;
    REQUIRE(a[i] < cols);
    REQUIRE_FALSE(seen[a[i]]);
    seen[a[i]] = 1;
    REQUIRE(std::isfinite(c[i * cols + a[i]]));  // forbidden pairs are never made
    total += c[i * cols + a[i]];
    ++*pairs;
  }
  return total;
}

}  // namespace

TEST_CASE("linear_assignment: the optimum of exhaustive search on random matrices", "[track][assignment]") {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> size(1, 5), value(0, 20), forbid(0, 5);
  for (int trial = 0; trial < 400; ++trial) {
    const int rows = size(rng), cols = size(rng);
    std::vector<double> c(rows * cols);
    for (double& x : c) x = value(rng) * 0.5 - 3;  // ties on purpose: only the total is unique
    if (trial % 2)
      for (double& x : c)
        if (forbid(rng) == 0) x = (trial % 4 == 1) ? kInf : NAN;
    INFO("trial " << trial << ": " << rows << " x " << cols);
    int pairs = 0;
    const double total = check_and_total(linear_assignment(c, rows, cols), c, rows, cols, &pairs);
    std::vector<char> used(cols, 0);
    Best best;
    search_complete(c, rows, cols, 0, used, std::max(0, rows - cols), 0, 0.0, best);
    CHECK(pairs == best.pairs);
    CHECK(total == Approx(best.cost).margin(1e-9));

    const double limit = value(rng) * 0.5 - 2;  // sometimes below every cost
    const std::vector<int> lim = linear_assignment(c, rows, cols, limit);
    const double made = check_and_total(lim, c, rows, cols, &pairs);
    for (int i = 0; i < rows; ++i)
      if (lim[i] >= 0) CHECK(c[i * cols + lim[i]] < limit);
    std::fill(used.begin(), used.end(), 0);
    CHECK(made + (rows + cols - 2 * pairs) * limit / 2 ==
          Approx(search_limited(c, rows, cols, limit, 0, used, 0.0)).margin(1e-9));
  }
}

TEST_CASE("linear_assignment: cost_limit leaves rows unmatched and can change the pairs", "[track][assignment]") {
  // Without a limit the cheapest complete assignment is (0,1) + (1,0) = 4,
  // against (0,0) + (1,1) = 101.
  const std::vector<double> c = {1, 2,
                                 2, 100};
  CHECK(linear_assignment(c, 2, 2) == std::vector<int>{1, 0});
  // Limit 2.5: each unmatched row or column costs 1.25. (0,1) + (1,0) = 4;
  // (0,0) alone = 1 + 1.25 (row 1) + 1.25 (column 1) = 3.5; nothing = 5.
  CHECK(linear_assignment(c, 2, 2, 2.5) == std::vector<int>{0, -1});
  // Limit 3: 4 against 1 + 1.5 + 1.5 = 4, a tie; limit 3.2: 4 < 4.2, both pairs.
  CHECK(linear_assignment(c, 2, 2, 3.2) == std::vector<int>{1, 0});
  // Limit 1: no cost is < 1.
  CHECK(linear_assignment(c, 2, 2, 1.0) == std::vector<int>{-1, -1});
  // A cost equal to the limit is not a pair.
  CHECK(linear_assignment({2.0}, 1, 1, 2.0) == std::vector<int>{-1});
  // Rectangular, as ByteTrack's association (3 tracks × 2 detections, 1 − IoU, limit 0.8):
  // track 2's only candidate costs 0.9 and stays unmatched.
  const std::vector<double> r = {0.1, 0.95,
                                 0.9, 0.3,
                                 0.9, 0.95};
  CHECK(linear_assignment(r, 3, 2, 0.8) == std::vector<int>{0, 1, -1});
}

TEST_CASE("linear_assignment: empty matrices and forbidden pairs", "[track][assignment]") {
  CHECK(linear_assignment({}, 0, 0).empty());
  CHECK(linear_assignment({}, 0, 4).empty());
  CHECK(linear_assignment({}, 3, 0) == std::vector<int>{-1, -1, -1});
  CHECK(linear_assignment({}, 3, 0, 0.5) == std::vector<int>{-1, -1, -1});
  CHECK(max_score_assignment({}, 2, 0) == std::vector<int>{-1, -1});
  // Column 0 is forbidden to both rows: one pair only, the cheaper.
  CHECK(linear_assignment({kInf, 1, NAN, 2}, 2, 2) == std::vector<int>{1, -1});
  CHECK(linear_assignment({kInf, 1, -kInf, 2}, 2, 2, 5.0) == std::vector<int>{1, -1});
  // All forbidden.
  CHECK(linear_assignment({NAN, kInf}, 1, 2) == std::vector<int>{-1});
  CHECK_THROWS(linear_assignment({1, 2, 3}, 2, 2));
}

TEST_CASE("max_score_assignment: the largest total, then pairs at or under min_score dropped", "[track][assignment]") {
  // (0,1) + (1,0) = 1.65 beats (0,0) + (1,1) = 0.9.
  const std::vector<double> s = {0.9, 0.8,
                                 0.85, 0};
  CHECK(max_score_assignment(s, 2, 2) == std::vector<int>{1, 0});
  // The pairs are chosen first, then (0,1) at 0.8 ≤ 0.82 is dropped (row 0 does
  // not fall back to column 0).
  CHECK(max_score_assignment(s, 2, 2, 0.82) == std::vector<int>{-1, 0});
  // A zero-score pair made by the assignment is dropped at the default 0.
  CHECK(max_score_assignment({0.5, 0, 0, 0}, 2, 2) == std::vector<int>{0, -1});
  // 1 × 3 and 3 × 1.
  CHECK(max_score_assignment({0.2, 0.7, 0.4}, 1, 3) == std::vector<int>{1});
  CHECK(max_score_assignment({0.2, 0.7, 0.4}, 3, 1) == std::vector<int>{-1, 0, -1});
}
