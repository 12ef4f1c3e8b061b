#pragma once
// The Rauch–Tung–Striebel fixed-interval smoother of a linear Kalman filter:
// once a sequence has been filtered forward, a backward pass gives every step
// the estimate conditioned on all measurements, before and after it (Rauch,
// Tung & Striebel, AIAA J. 1965). An offline tool can use it on a recorded
// sequence; a live one cannot (it needs the future).
//
// The filter records one step per time step: the predicted mean and
// covariance (k|k−1), the filtered ones (k|k; equal to the predicted where no
// measurement came) and the transition F that led there. `rts_smooth`
// replaces the filtered ones by the smoothed (k|N):
//   C_k = P_k|k F_{k+1}ᵀ P_{k+1|k}⁻¹
//   x_k|N = x_k|k + C_k (x_{k+1|N} − x_{k+1|k})
//   P_k|N = P_k|k + C_k (P_{k+1|N} − P_{k+1|k}) C_kᵀ
// A step marked `start` (the state initialised or restarted there) is not
// linked to the one before: each run between starts is smoothed on its own.
//
//   std::vector<FilterStep<4>> steps;   // filled while filtering
//   rts_smooth(steps);                  // steps[k].mean is now x_k|N
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <vector>

namespace omnidist::track {

template <int N>
struct FilterStep {
  using Vec = Eigen::Matrix<double, N, 1>;
  using Mat = Eigen::Matrix<double, N, N>;
  int frame = 0;        ///< the time step (the tracker's frame)
  bool start = false;   ///< initialised here: no transition from the step before
  Mat f = Mat::Identity();      ///< transition from the step before
  Vec pred_mean = Vec::Zero();  ///< k|k−1
  Mat pred_cov = Mat::Identity();
  Vec mean = Vec::Zero();       ///< k|k; k|N after rts_smooth
  Mat cov = Mat::Identity();
};

/// The backward pass, in place (see the header comment).
template <int N>
void rts_smooth(std::vector<FilterStep<N>>& steps) {
  using Mat = typename FilterStep<N>::Mat;
  for (size_t i = steps.size(); i-- > 1;) {
    const FilterStep<N>& next = steps[i];
    FilterStep<N>& s = steps[i - 1];
    if (next.start) continue;
    // Cᵀ = P_{k+1|k}⁻¹ F P_k|k (both covariances symmetric).
    const Mat ct = next.pred_cov.ldlt().solve(next.f * s.cov);
    const Mat c = ct.transpose();
    s.mean += c * (next.mean - next.pred_mean);
    s.cov += c * (next.cov - next.pred_cov) * ct;
    s.cov = 0.5 * (s.cov + s.cov.transpose());
  }
}

}  // namespace omnidist::track
