// The ground-plane filter against analytic truth: the polar Jacobian against
// finite differences, a straight constant-velocity pass (the filter converges
// to the true velocity and follows the range rate through the closest
// approach, where a range-only filter cannot), the validation gate on a
// planted outlier, the closest approach and time to collision of known
// motions, and the tracker with a calibrated camera.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/geometry/camera.hpp"
#include "omnidist/track/byte_tracker.hpp"
#include "omnidist/track/ground_filter.hpp"

using namespace omnidist;
using namespace omnidist::track;

namespace {

PolarMeasurement polar_of(double x, double y, double sr, double sp) {
  return {std::hypot(x, y), std::atan2(y, x), sr, sp};
}

}  // namespace

TEST_CASE("ground filter: the polar Jacobian equals finite differences", "[track][ground]") {
  for (const auto& [r, phi] : std::vector<std::pair<double, double>>{{2.6, 0.3}, {15.0, -2.5}, {0.4, 3.0}}) {
    const Eigen::Matrix2d j = polar_jacobian(r, phi);
    const double h = 1e-6;
    auto xy = [](double rr, double pp) { return Eigen::Vector2d(rr * std::cos(pp), rr * std::sin(pp)); };
    const Eigen::Vector2d dr = (xy(r + h, phi) - xy(r - h, phi)) / (2 * h);
    const Eigen::Vector2d dp = (xy(r, phi + h) - xy(r, phi - h)) / (2 * h);
    CHECK(j(0, 0) == Approx(dr(0)).margin(1e-8));
    CHECK(j(1, 0) == Approx(dr(1)).margin(1e-8));
    CHECK(j(0, 1) == Approx(dp(0)).margin(1e-8));
    CHECK(j(1, 1) == Approx(dp(1)).margin(1e-8));
    // The covariance: σr along the ray, r·σφ across it.
    const Eigen::Matrix2d c = polar_covariance(r, phi, 0.3, 0.02);
    const Eigen::Vector2d along(std::cos(phi), std::sin(phi)), across(-std::sin(phi), std::cos(phi));
    CHECK(along.dot(c * along) == Approx(0.09));
    CHECK(across.dot(c * across) == Approx(r * r * 4e-4));
    CHECK(along.dot(c * across) == Approx(0).margin(1e-12));
  }
  CHECK(wrap_angle(3 * M_PI / 2) == Approx(-M_PI / 2));
  CHECK(wrap_angle(-M_PI) == Approx(M_PI));
}

TEST_CASE("ground filter: a straight constant-velocity pass", "[track][ground]") {
  // A car passing 2.6 m from the camera at 11 m/s, 10 fps, from x = −30 m to
  // +30 m; range read with σ 5 % (+0.1 m), azimuth with σ 0.01 rad.
  const double vx = 11, y0 = 2.6, dt = 0.1;
  std::mt19937 rng(5);
  std::normal_distribution<double> n01(0, 1);
  GroundKalman kf({1.0, 10.0, 9.21, 3});
  RangeKalman rkf(RangeKalmanOptions{2.0, 3.0});
  GroundState s;
  RangeState rs;
  double rate_err = 0, range_rate_err = 0;
  int n = 0;
  for (int f = 0; f <= 55; ++f) {
    const double x = -30 + vx * dt * f, r = std::hypot(x, y0), phi = std::atan2(y0, x);
    const double sr = 0.1 + 0.05 * r;
    const PolarMeasurement z{r + sr * n01(rng), phi + 0.01 * n01(rng), sr, 0.01};
    if (f > 0) kf.predict(s, dt), rkf.predict(rs, dt);
    kf.update(s, z);
    rkf.update(rs, z.r, sr);
    if (f >= 20) {  // from 2 s on
      CHECK(s.mean(2) == Approx(vx).margin(0.8));
      CHECK(s.mean(3) == Approx(0).margin(0.8));
    }
    if (std::abs(x) < 8) {  // through the closest approach
      const double true_rate = x * vx / r;
      rate_err += std::abs(range_rate(s) - true_rate);
      range_rate_err += std::abs(rs.mean(1) - true_rate);
      ++n;
    }
  }
  REQUIRE(n > 10);
  CHECK(rate_err / n < 1.5);                    // m/s, where the range rate swings from −10 to +10
  CHECK(rate_err / n < 0.25 * range_rate_err / n);  // the range-only filter lags it
  CHECK(s.gated <= 3);  // a true pass falls outside the 99 % gate rarely
}

TEST_CASE("ground filter: the gate holds off a planted outlier, counted", "[track][ground]") {
  auto run = [](double gate, double jump) {
    GroundKalman kf({1.0, 5.0, gate, 3});
    GroundState s;
    for (int f = 0; f < 30; ++f) {
      if (f) kf.predict(s, 0.1);
      kf.update(s, polar_of(10, 0, 0.3, 0.01));
    }
    kf.predict(s, 0.1);
    const GroundUpdate u = kf.update(s, polar_of(10 + jump, 0, 0.3, 0.01));
    return std::make_pair(u, s);
  };
  const auto [g, gs] = run(9.21, 8.0);
  const auto [o, os] = run(0, 8.0);
  CHECK(g.gated);
  CHECK(gs.gated == 1);
  CHECK_FALSE(o.gated);
  CHECK(o.nis == Approx(g.nis));
  // Gated, it moves the position only as far as the gate's edge allows.
  CHECK(gs.mean(0) - 10 < 0.5 * (os.mean(0) - 10));
  CHECK(gs.mean(0) > 10);  // less, not nothing
  // A reading inside the gate is not touched by it.
  const auto [in, ins] = run(9.21, 0.2);
  const auto [in0, ins0] = run(0, 0.2);
  CHECK_FALSE(in.gated);
  CHECK(ins.mean(0) == Approx(ins0.mean(0)));
}

TEST_CASE("ground filter: three gated readings in a row restart the track there", "[track][ground]") {
  GroundKalman kf({1.0, 5.0, 9.21, 3});
  GroundState s;
  for (int f = 0; f < 20; ++f) {
    if (f) kf.predict(s, 0.1);
    kf.update(s, polar_of(10, 0, 0.3, 0.01));
  }
  GroundUpdate u;
  for (int k = 0; k < 3; ++k) {
    kf.predict(s, 0.1);
    u = kf.update(s, polar_of(0, 20, 0.3, 0.01));
    CHECK(u.gated);
  }
  CHECK(u.reset);
  CHECK(s.resets == 1);
  CHECK(s.mean(0) == Approx(0).margin(1e-9));
  CHECK(s.mean(1) == Approx(20));
}

TEST_CASE("ground filter: derived range rate, bearing rate, closest approach, time to collision", "[track][ground]") {
  GroundState s;
  s.initialised = true;
  s.mean << -10, 2, 5, 0;  // passing 2 m away at 5 m/s, 10 m before the closest approach
  const double r = std::hypot(10.0, 2.0);
  CHECK(ground_range(s) == Approx(r));
  CHECK(range_rate(s) == Approx(-10 * 5 / r));
  CHECK(bearing(s) == Approx(std::atan2(2, -10)));
  CHECK(bearing_rate(s) == Approx((-10 * 0 - 2 * 5) / (r * r)));
  auto c = closest_approach(s);
  CHECK(c.time == Approx(2.0));
  CHECK(c.distance == Approx(2.0));
  s.mean << 10, 2, 5, 0;  // past it: the closest is now
  c = closest_approach(s);
  CHECK(c.time == 0);
  CHECK(c.distance == Approx(ground_range(s)));
  CHECK(time_to_collision(10, -2) == Approx(5));
  CHECK(std::isinf(time_to_collision(10, 0.5)));
  // The derived range's σ: the covariance along the ray.
  s.cov.setZero();
  s.cov(0, 0) = 0.04, s.cov(1, 1) = 1.0;  // 0.2 m along x, 1 m along y
  s.mean << 5, 0, 0, 0;
  CHECK(ground_range_sigma(s) == Approx(0.2));
}

TEST_CASE("tracker: the ground filter through a calibrated camera", "[track][ground][tracker]") {
  // A level equidistant camera 2 m up; an object walks along y = 6 m from
  // x = 12 m towards x = 3 m at 3 m/s. Its box has the foot pixel as the
  // corner nearest the principal point (the foot-point rule), distances exact.
  const geometry::Camera cam(geometry::Lens::equidistant(100), 256, 256, 512, 512, geometry::Pose{2.0});
  TrackerOptions o;
  o.filter = "ground";
  ByteTracker t(o, 10, cam);
  CHECK(t.filter() == "ground");
  TrackOutput last;
  double x = 0;
  for (int f = 0; f < 30; ++f) {
    x = 12 - 0.3 * f;
    const auto px = cam.world_to_pixel(Eigen::Vector3d(x, 6, 2));
    REQUIRE(px);
    eval::Detection d;
    d.x1 = float(px->x()), d.y1 = float(px->y()), d.x2 = d.x1 + 30, d.y2 = d.y1 + 50;
    d.score = 0.9f;
    d.distance = float(std::hypot(x, 6.0));
    const auto out = t.update({d});
    REQUIRE(out.size() == 1);
    last = out[0];
  }
  const double r = std::hypot(x, 6.0);
  CHECK(last.distance == Approx(r).margin(0.1));
  CHECK(last.range_rate == Approx(x * -3 / r).margin(0.3));
  CHECK(last.bearing == Approx(std::atan2(6, x)).margin(0.01));
  CHECK(last.bearing_rate == Approx(6 * 3 / (r * r)).margin(0.05));
  CHECK(last.cpa_distance == Approx(6).margin(0.4));
  CHECK(last.cpa_time == Approx(x / 3).margin(0.3));
  CHECK(last.ttc == Approx(r / (x * 3 / r)).margin(0.5));
  // Without a camera the ground filter cannot run: an error naming the key; auto falls back to range.
  CHECK_THROWS_WITH(ByteTracker(o, 10), Catch::Contains("track.filter"));
  o.filter = "auto";
  ByteTracker fallback(o, 10);
  CHECK(fallback.filter() == "range");
  CHECK_THROWS_WITH(TrackerOptions::from_config(Config::defaults({"track.filter=plane"})),
                    Catch::Contains("track.filter"));
}

TEST_CASE("ground filter: process noise per class", "[track][ground]") {
  // Q per axis: σa² [[dt⁴/4, dt³/2], [dt³/2, dt²]], from the options or a per-class σa.
  GroundKalman kf({2.0, 5.0, 9.21, 3});
  GroundState s;
  s.initialised = true;
  s.cov.setZero();
  kf.predict(s, 0.1);
  CHECK(s.cov(0, 0) == Approx(4 * 1e-4 / 4));
  CHECK(s.cov(0, 2) == Approx(4 * 1e-3 / 2));
  CHECK(s.cov(3, 3) == Approx(4 * 1e-2));
  s.cov.setZero();
  kf.predict(s, 0.1, 10.0);
  CHECK(s.cov(3, 3) == Approx(100 * 1e-2));
  const auto o = TrackerOptions::from_config(Config::defaults({"track.ground_accel_per_class=[1.5,15]"}));
  REQUIRE(o.ground_accel_per_class.size() == 2);
  CHECK(o.ground_accel_per_class[1] == 15);
  CHECK_THROWS_WITH(TrackerOptions::from_config(Config::defaults({"track.ground_accel_per_class=[1,0]"})),
                    Catch::Contains("track.ground_accel_per_class"));
  // The initial velocity σ: the options', or the one given (per class), also on a restart.
  GroundState a, b;
  kf.initiate(a, polar_of(4, 3, 0.3, 0.01));
  kf.update(b, polar_of(4, 3, 0.3, 0.01), 10.0);
  CHECK(a.cov(2, 2) == Approx(25));
  CHECK(b.cov(3, 3) == Approx(100));
  const auto v = TrackerOptions::from_config(Config::defaults({"track.ground_velocity_sigma_per_class=[5,10]"}));
  REQUIRE(v.ground_velocity_sigma_per_class.size() == 2);
  CHECK(v.ground_velocity_sigma_per_class[1] == 10);
  CHECK_THROWS_WITH(TrackerOptions::from_config(Config::defaults({"track.ground_velocity_sigma_per_class=[-1]"})),
                    Catch::Contains("track.ground_velocity_sigma_per_class"));
}

TEST_CASE("tracker: the foot point's ground distance corrects a biased distance, per class", "[track][ground][tracker]") {
  // A level equidistant camera 2 m up; an object walks along y = 5 m from
  // x = 8 m to x = 2 m; the detector reads its distance 20 % long. Its box has
  // the true foot pixel as the point nearest the principal point.
  const geometry::Camera cam(geometry::Lens::equidistant(100), 256, 256, 512, 512, geometry::Pose{2.0});
  auto run = [&](std::vector<int> classes, int cls, double rel = 0.01) {
    TrackerOptions o;
    o.filter = "ground";
    o.foot_range_classes = std::move(classes);
    o.foot_sigma_rel = rel;
    ByteTracker t(o, 10, cam);
    TrackOutput last;
    for (int f = 0; f < 20; ++f) {
      const double x = 8 - 0.3 * f;
      const auto px = cam.world_to_pixel(Eigen::Vector3d(x, 5, 2));
      REQUIRE(px);
      eval::Detection d;
      const float w = 20, h = 30, u = float(px->x()), v = float(px->y());
      d.x1 = u < 256 ? u - w : u, d.x2 = d.x1 + w;  // the corner at the foot pixel faces the centre
      d.y1 = v < 256 ? v - h : v, d.y2 = d.y1 + h;
      d.score = 0.9f, d.cls = cls;
      d.distance = float(1.2 * std::hypot(x, 5.0));
      const auto out = t.update({d});
      REQUIRE(out.size() == 1);
      last = out[0];
    }
    return last.distance;
  };
  const double truth = std::hypot(8 - 0.3 * 19, 5.0);
  CHECK(run({}, 0) > truth + 0.6);           // the detector's bias alone
  CHECK(run({0}, 0) == Approx(truth).margin(0.2));  // the geometric reading, precise here, takes over
  // With a wider geometric σ the two are weighed: between the truth and the biased reading.
  const double weighed = run({0}, 0, 0.08);
  CHECK(weighed > truth + 0.1);
  CHECK(weighed < run({}, 0) - 0.1);
  CHECK(run({0}, 1) == Approx(run({}, 1)));  // a class not listed is untouched
  CHECK_THROWS_WITH(TrackerOptions::from_config(Config::defaults({"track.foot_range_classes=[-1]"})),
                    Catch::Contains("track.foot_range_classes"));
}
