#pragma once
// Rectangular linear assignment (the shortest-augmenting-path form of the
// Hungarian method, with row and column potentials): O(n² m) for n ≤ m, which
// is instant for the few hundred tracks and detections of a frame. Tracking
// association (ByteTrack's lap.lapjv with a cost limit) and the MOT metrics
// (TrackEval's scipy linear_sum_assignment) both go through it, so the two
// agree on what an optimal matching is.
//
// A non-finite cost (inf, -inf, NaN) marks a forbidden pair: it is never
// assigned. Among the assignments of allowed pairs, the ones with the most
// pairs win, and among those the cheapest (scipy instead refuses a matrix
// whose forbidden pairs leave no complete assignment). Where several
// assignments cost the same, which one is returned is unspecified.
#include <limits>
#include <vector>

namespace omnidist::track {

/// Minimum-cost assignment on a rows × cols cost matrix (row-major). Returns,
/// per row, its column or -1. With `cost_limit` (as ByteTrack's lap.lapjv
/// extend_cost/cost_limit): a pair is only made when its cost is < cost_limit, and the total
/// over made pairs plus cost_limit/2 per unmatched row and per unmatched column is minimal.
std::vector<int> linear_assignment(const std::vector<double>& cost, int rows, int cols,
                                   double cost_limit = std::numeric_limits<double>::infinity());

/// Maximum-total-score assignment (scipy linear_sum_assignment on -score, as TrackEval uses):
/// pairs with score <= min_score (default 0) are dropped from the result afterwards. Per row: column or -1.
std::vector<int> max_score_assignment(const std::vector<double>& score, int rows, int cols, double min_score = 0.0);

}  // namespace omnidist::track
