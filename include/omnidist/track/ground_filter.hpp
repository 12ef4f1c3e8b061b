#pragma once
// A track's position on the ground plane around the camera: state
// [x, y, vx, vy] (metres and m/s, world frame of geometry/camera.hpp with the
// origin at the camera's nadir point), constant velocity with white
// acceleration noise, stepped in seconds. A 360° camera sees the whole ground
// around it, and there an object passing, crossing or approaching moves on a
// straight line, which a filter on the range alone cannot follow (a car
// passing 2.6 m away at 11 m/s accelerates its range at v²/r ≈ 45 m/s²).
//
// A measurement is a detection's ground distance r and the azimuth φ of its
// foot point (the ray of geometry/foot_point.hpp): the position
// (r cos φ, r sin φ) with the covariance J diag(σr², σφ²) Jᵀ of the polar
// noise mapped through the Jacobian J = ∂(x, y)/∂(r, φ), evaluated at the
// predicted range (so that a reading which comes out short does not weigh
// more). An innovation outside the validation gate (squared Mahalanobis
// distance above `gate`, χ² with 2 degrees of freedom) updates less: its
// noise is scaled until it lies on the gate; a track whose measurements fall
// outside `reset_after` times in a row is started again from the latest.
// The range, range rate, bearing and bearing rate are derived from the state,
// as are the closest point of approach and the time to collision.
//
//   GroundKalman kf({/*accel_sigma=*/1.5});
//   GroundState s;
//   kf.initiate(s, {r, phi, sigma_r, sigma_phi});
//   kf.predict(s, 0.1);
//   kf.update(s, {r2, phi2, sigma_r2, sigma_phi2});
//   double rate = range_rate(s);
#include <Eigen/Core>

namespace omnidist::track {

using Vec4g = Eigen::Matrix<double, 4, 1>;
using Mat4g = Eigen::Matrix<double, 4, 4>;

struct GroundState {
  Vec4g mean = Vec4g::Zero();  ///< x, y (m), vx, vy (m/s)
  Mat4g cov = Mat4g::Identity();
  bool initialised = false;
  long gated = 0;         ///< measurements that fell outside the gate (updated less)
  int gated_in_row = 0;   ///< of the latest ones, consecutively
  long resets = 0;        ///< restarts after `reset_after` gated measurements in a row
};

/// One polar measurement: ground distance (m), azimuth (rad) and their σ.
struct PolarMeasurement {
  double r = 0, phi = 0, sigma_r = 1, sigma_phi = 0.05;
};

struct GroundKalmanOptions {
  double accel_sigma = 1.5;     ///< white acceleration noise per axis (m/s²)
  double velocity_sigma = 5.0;  ///< initial velocity uncertainty per axis (m/s)
  double gate = 9.21;           ///< validation gate on the squared Mahalanobis distance (χ²₂ 99 %); <= 0: none
  int reset_after = 3;          ///< gated measurements in a row that restart the track's state; 0: never
};

/// ∂(x, y)/∂(r, φ) of x = r cos φ, y = r sin φ.
Eigen::Matrix2d polar_jacobian(double r, double phi);
/// J diag(σr², σφ²) Jᵀ at (r, φ).
Eigen::Matrix2d polar_covariance(double r, double phi, double sigma_r, double sigma_phi);
/// φ wrapped into (−π, π].
double wrap_angle(double a);

/// What an update did.
struct GroundUpdate {
  double nis = 0;      ///< squared Mahalanobis distance of the innovation
  bool gated = false;  ///< outside the gate: its noise was scaled up
  bool reset = false;  ///< the state was started again from this measurement
};

class GroundKalman {
 public:
  explicit GroundKalman(GroundKalmanOptions o = {}) : opt_(o) {}
  /// `velocity_sigma` < 0: the options' initial velocity σ (else a per-class one).
  void initiate(GroundState& s, const PolarMeasurement& z, double velocity_sigma = -1) const;
  /// `accel_sigma` < 0: the options' value (else a per-class one).
  void predict(GroundState& s, double dt, double accel_sigma = -1) const;
  /// A first measurement, or a restart after the gate, initiates with `velocity_sigma`.
  GroundUpdate update(GroundState& s, const PolarMeasurement& z, double velocity_sigma = -1) const;
  const GroundKalmanOptions& options() const { return opt_; }

 private:
  GroundKalmanOptions opt_;
};

/// Derived from the state (world frame; the camera at the origin).
double ground_range(const GroundState& s);
double range_rate(const GroundState& s);    ///< m/s; < 0 approaching
double bearing(const GroundState& s);       ///< rad, atan2(y, x)
double bearing_rate(const GroundState& s);  ///< rad/s
/// σ of the derived range (first order: ∇r P ∇rᵀ).
double ground_range_sigma(const GroundState& s);

/// The closest point of approach of constant-velocity motion p + v·t:
/// t = −p·v / |v|² when that is ahead (t > 0), else now (t = 0).
struct ClosestApproach {
  double distance = 0;  ///< m
  double time = 0;      ///< s from now; 0 when the object is not closing in
};
ClosestApproach closest_approach(const GroundState& s);

/// Time to collision r / −ṙ (s) while the range closes (ṙ < 0); +inf otherwise.
double time_to_collision(double range, double range_rate);

}  // namespace omnidist::track
