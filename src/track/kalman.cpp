#include "omnidist/track/kalman.hpp"

#include <Eigen/Cholesky>

namespace omnidist::track {

namespace {

Mat8 motion() {  // x' = x + v (one frame)
  Mat8 f = Mat8::Identity();
  for (int i = 0; i < 4; ++i) f(i, 4 + i) = 1;
  return f;
}

Vec4 squares(double a, double b, double c, double d) { return Vec4(a * a, b * b, c * c, d * d); }

}  // namespace

BoxState BoxKalman::initiate(const Vec4& z) const {
  BoxState s;
  s.mean.head<4>() = z;
  s.mean.tail<4>().setZero();
  const double h = z(3), p = 2 * kStdPosition * h, v = 10 * kStdVelocity * h;
  Vec8 var;
  var << p * p, p * p, 1e-4, p * p, v * v, v * v, 1e-10, v * v;
  s.cov = var.asDiagonal();
  return s;
}

void BoxKalman::predict(BoxState& s) const {
  const double h = s.mean(3), p = kStdPosition * h, v = kStdVelocity * h;
  Vec8 var;
  var << squares(p, p, 1e-2, p), squares(v, v, 1e-5, v);
  static const Mat8 f = motion();
  s.mean = f * s.mean;
  s.cov = f * s.cov * f.transpose() + Mat8(var.asDiagonal());
}

void BoxKalman::project(const BoxState& s, Vec4& mean, Eigen::Matrix4d& cov) const {
  const double h = s.mean(3), p = kStdPosition * h;
  mean = s.mean.head<4>();
  cov = s.cov.topLeftCorner<4, 4>() + Eigen::Matrix4d(squares(p, p, 1e-1, p).asDiagonal());
}

void BoxKalman::update(BoxState& s, const Vec4& z) const {
  Vec4 m;
  Eigen::Matrix4d sc;
  project(s, m, sc);
  // K = P Hᵀ S⁻¹ (H selects the first four states), by Cholesky as the reference.
  const Eigen::Matrix<double, 8, 4> pht = s.cov.leftCols<4>();
  const Eigen::Matrix<double, 8, 4> k = sc.llt().solve(pht.transpose()).transpose();
  s.mean += k * (z - m);
  s.cov -= k * sc * k.transpose();
}

void RangeKalman::initiate(RangeState& s, double d, double sigma) const {
  s.mean = Eigen::Vector2d(d, 0);
  s.cov = Eigen::Vector2d(sigma * sigma, opt_.velocity_sigma * opt_.velocity_sigma).asDiagonal();
  s.initialised = true;
}

void RangeKalman::predict(RangeState& s, double dt) const {
  if (!s.initialised || dt <= 0) return;
  Eigen::Matrix2d f;
  f << 1, dt, 0, 1;
  const double a2 = opt_.accel_sigma * opt_.accel_sigma;
  Eigen::Matrix2d q;
  q << dt * dt * dt * dt / 4, dt * dt * dt / 2, dt * dt * dt / 2, dt * dt;
  s.mean = f * s.mean;
  s.cov = f * s.cov * f.transpose() + a2 * q;
}

void RangeKalman::update(RangeState& s, double d, double sigma) const {
  if (!s.initialised) return initiate(s, d, sigma);
  const double innov_var = s.cov(0, 0) + sigma * sigma;
  const Eigen::Vector2d k = s.cov.col(0) / innov_var;
  s.mean += k * (d - s.mean(0));
  // Joseph-free form (P − K H P); H = [1, 0].
  s.cov -= (k * s.cov.row(0)).eval();
}

}  // namespace omnidist::track
