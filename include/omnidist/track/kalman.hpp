#pragma once
// The Kalman filters of a track: the box (ByteTrack's / DeepSORT's
// constant-velocity filter on centre x, centre y, aspect ratio w/h and height,
// noise scaled by the height) and the range (distance and range rate,
// constant velocity with white acceleration noise, in seconds).
//
//   BoxKalman kf;
//   auto s = kf.initiate({cx, cy, w / h, h});
//   kf.predict(s);
//   kf.update(s, {cx2, cy2, w2 / h2, h2});
#include <Eigen/Core>

namespace omnidist::track {

using Vec4 = Eigen::Matrix<double, 4, 1>;
using Vec8 = Eigen::Matrix<double, 8, 1>;
using Mat8 = Eigen::Matrix<double, 8, 8>;

/// Box state: mean [cx, cy, a, h, vcx, vcy, va, vh] (per frame) and its covariance.
struct BoxState {
  Vec8 mean = Vec8::Zero();
  Mat8 cov = Mat8::Identity();
};

/// ByteTrack's filter (yolox/tracker/kalman_filter.py): one frame per step;
/// position noise height/20, velocity noise height/160.
class BoxKalman {
 public:
  static constexpr double kStdPosition = 1.0 / 20, kStdVelocity = 1.0 / 160;
  /// From a measurement [cx, cy, a, h]: velocities 0, wide covariance.
  BoxState initiate(const Vec4& z) const;
  /// One frame ahead.
  void predict(BoxState& s) const;
  /// The measurement's predicted mean and covariance (H x, H P Hᵀ + R).
  void project(const BoxState& s, Vec4& mean, Eigen::Matrix4d& cov) const;
  void update(BoxState& s, const Vec4& z) const;
};

/// Range state: [d (m), ḋ (m/s)].
struct RangeState {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  Eigen::Matrix2d cov = Eigen::Matrix2d::Identity();
  bool initialised = false;
};

struct RangeKalmanOptions {
  double accel_sigma = 2.0;      ///< white acceleration noise (m/s²): how fast the range rate may change
  double velocity_sigma = 3.0;   ///< initial uncertainty of the range rate (m/s)
};

/// Constant velocity in the range: F = [[1, dt], [0, 1]],
/// Q = σa² [[dt⁴/4, dt³/2], [dt³/2, dt²]]; measurement d with variance σ².
class RangeKalman {
 public:
  explicit RangeKalman(RangeKalmanOptions o = {}) : opt_(o) {}
  void initiate(RangeState& s, double d, double sigma) const;
  void predict(RangeState& s, double dt) const;
  void update(RangeState& s, double d, double sigma) const;
  const RangeKalmanOptions& options() const { return opt_; }

 private:
  RangeKalmanOptions opt_;
};

}  // namespace omnidist::track
