#include "omnidist/track/ground_filter.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>

namespace omnidist::track {

Eigen::Matrix2d polar_jacobian(double r, double phi) {
  Eigen::Matrix2d j;
  j << std::cos(phi), -r * std::sin(phi), std::sin(phi), r * std::cos(phi);
  return j;
}

Eigen::Matrix2d polar_covariance(double r, double phi, double sigma_r, double sigma_phi) {
  const Eigen::Matrix2d j = polar_jacobian(r, phi);
  const Eigen::Vector2d var(sigma_r * sigma_r, sigma_phi * sigma_phi);
  return j * var.asDiagonal() * j.transpose();
}

double wrap_angle(double a) {
  a = std::remainder(a, 2 * M_PI);
  return a <= -M_PI ? a + 2 * M_PI : a;
}

void GroundKalman::initiate(GroundState& s, const PolarMeasurement& z, double velocity_sigma) const {
  const double vs = velocity_sigma >= 0 ? velocity_sigma : opt_.velocity_sigma;
  s.mean << z.r * std::cos(z.phi), z.r * std::sin(z.phi), 0, 0;
  s.cov.setZero();
  s.cov.topLeftCorner<2, 2>() = polar_covariance(z.r, z.phi, z.sigma_r, z.sigma_phi);
  // A floor keeps the position covariance positive definite at r = 0.
  s.cov(0, 0) += 1e-6, s.cov(1, 1) += 1e-6;
  s.cov(2, 2) = s.cov(3, 3) = vs * vs;
  s.initialised = true;
  s.gated_in_row = 0;
}

void GroundKalman::predict(GroundState& s, double dt, double accel_sigma) const {
  if (!s.initialised || dt <= 0) return;
  const double a = accel_sigma >= 0 ? accel_sigma : opt_.accel_sigma, a2 = a * a;
  Mat4g f = Mat4g::Identity();
  f(0, 2) = f(1, 3) = dt;
  // Per axis: σa² [[dt⁴/4, dt³/2], [dt³/2, dt²]].
  Mat4g q = Mat4g::Zero();
  q(0, 0) = q(1, 1) = a2 * dt * dt * dt * dt / 4;
  q(0, 2) = q(2, 0) = q(1, 3) = q(3, 1) = a2 * dt * dt * dt / 2;
  q(2, 2) = q(3, 3) = a2 * dt * dt;
  s.mean = f * s.mean;
  s.cov = f * s.cov * f.transpose() + q;
}

GroundUpdate GroundKalman::update(GroundState& s, const PolarMeasurement& z, double velocity_sigma) const {
  GroundUpdate u;
  if (!s.initialised) {
    initiate(s, z, velocity_sigma);
    return u;
  }
  const Eigen::Vector2d pos(z.r * std::cos(z.phi), z.r * std::sin(z.phi));
  // The noise at the predicted range and the measured azimuth.
  const double r_pred = ground_range(s);
  Eigen::Matrix2d r = polar_covariance(r_pred, z.phi, z.sigma_r, z.sigma_phi);
  r(0, 0) += 1e-6, r(1, 1) += 1e-6;
  const Eigen::Vector2d nu = pos - s.mean.head<2>();
  const Eigen::Matrix2d p_xx = s.cov.topLeftCorner<2, 2>();
  Eigen::Matrix2d sc = p_xx + r;
  u.nis = nu.dot(sc.llt().solve(nu));
  if (opt_.gate > 0 && u.nis > opt_.gate) {
    u.gated = true;
    ++s.gated;
    if (opt_.reset_after > 0 && ++s.gated_in_row >= opt_.reset_after) {
      const long g = s.gated, k = s.resets + 1;
      initiate(s, z, velocity_sigma);
      s.gated = g, s.resets = k;
      u.reset = true;
      return u;
    }
    // Scale the measurement noise until the innovation lies on the gate:
    // solve νᵀ (P + αR)⁻¹ ν = gate for α ≥ 1 by bisection on log α.
    double lo = 0, hi = std::log(u.nis / opt_.gate) + 1;
    for (int it = 0; it < 40; ++it) {
      const double mid = 0.5 * (lo + hi);
      const Eigen::Matrix2d sm = p_xx + std::exp(mid) * r;
      (nu.dot(sm.llt().solve(nu)) > opt_.gate ? lo : hi) = mid;
    }
    r *= std::exp(hi);
    sc = p_xx + r;
  } else {
    s.gated_in_row = 0;
  }
  // K = P Hᵀ S⁻¹ with H = [I 0].
  const Eigen::Matrix<double, 4, 2> pht = s.cov.leftCols<2>();
  const Eigen::Matrix<double, 4, 2> k = sc.llt().solve(pht.transpose()).transpose();
  s.mean += k * nu;
  // Joseph form: stays symmetric positive definite.
  Eigen::Matrix<double, 2, 4> h = Eigen::Matrix<double, 2, 4>::Zero();
  h(0, 0) = h(1, 1) = 1;
  const Mat4g ikh = Mat4g::Identity() - k * h;
  s.cov = ikh * s.cov * ikh.transpose() + k * r * k.transpose();
  return u;
}

double ground_range(const GroundState& s) { return std::hypot(s.mean(0), s.mean(1)); }

double range_rate(const GroundState& s) {
  const double r = ground_range(s);
  if (r < 1e-9) return std::hypot(s.mean(2), s.mean(3));  // under the camera: any motion moves away
  return (s.mean(0) * s.mean(2) + s.mean(1) * s.mean(3)) / r;
}

double bearing(const GroundState& s) { return std::atan2(s.mean(1), s.mean(0)); }

double bearing_rate(const GroundState& s) {
  const double r2 = s.mean(0) * s.mean(0) + s.mean(1) * s.mean(1);
  if (r2 < 1e-12) return 0;
  return (s.mean(0) * s.mean(3) - s.mean(1) * s.mean(2)) / r2;
}

double ground_range_sigma(const GroundState& s) {
  const double r = ground_range(s);
  if (r < 1e-9) return std::sqrt(std::max(0.0, 0.5 * (s.cov(0, 0) + s.cov(1, 1))));
  const Eigen::Vector2d g(s.mean(0) / r, s.mean(1) / r);
  return std::sqrt(std::max(0.0, g.dot(s.cov.topLeftCorner<2, 2>() * g)));
}

ClosestApproach closest_approach(const GroundState& s) {
  const Eigen::Vector2d p = s.mean.head<2>(), v = s.mean.tail<2>();
  ClosestApproach c;
  const double v2 = v.squaredNorm(), t = v2 > 1e-12 ? -p.dot(v) / v2 : 0.0;
  c.time = std::max(0.0, t);
  c.distance = (p + c.time * v).norm();
  return c;
}

double time_to_collision(double range, double rate) {
  if (!(rate < 0)) return std::numeric_limits<double>::infinity();
  return std::max(0.0, range) / -rate;
}

}  // namespace omnidist::track
