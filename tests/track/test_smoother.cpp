// The Rauch–Tung–Striebel smoother against independent truth: a constant
// without process noise (the smoothed estimate at every step is the mean of
// all measurements, the least-squares answer), a restart that splits the
// runs, the ground filter on a simulated pass with known noise (the smoothed
// range rate beats the filtered one against the analytic (x vx + y vy)/r),
// and the tracker's offline pass through a calibrated camera.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "omnidist/core/config.hpp"
#include "omnidist/geometry/camera.hpp"
#include "omnidist/track/byte_tracker.hpp"
#include "omnidist/track/ground_filter.hpp"
#include "omnidist/track/smoother.hpp"

using namespace omnidist;
using namespace omnidist::track;

namespace {

// A scalar filter on a constant (F = 1, Q = 0), recorded step by step.
std::vector<FilterStep<1>> filter_constant(const std::vector<double>& z, double sigma, std::vector<int> starts = {}) {
  std::vector<FilterStep<1>> steps;
  double m = 0, p = 0;
  for (size_t k = 0; k < z.size(); ++k) {
    FilterStep<1> st;
    st.frame = int(k);
    st.start = k == 0 || std::find(starts.begin(), starts.end(), int(k)) != starts.end();
    if (st.start) {
      m = z[k], p = sigma * sigma;
    } else {
      st.pred_mean(0) = m, st.pred_cov(0, 0) = p;
      const double g = p / (p + sigma * sigma);
      m += g * (z[k] - m), p *= 1 - g;
    }
    if (st.start) st.pred_mean(0) = m, st.pred_cov(0, 0) = p;
    st.mean(0) = m, st.cov(0, 0) = p;
    steps.push_back(st);
  }
  return steps;
}

double mean_of(const std::vector<double>& z, size_t a, size_t b) {
  double s = 0;
  for (size_t i = a; i < b; ++i) s += z[i];
  return s / double(b - a);
}

}  // namespace

TEST_CASE("smoother: a constant without process noise smooths to the mean of all readings", "[track][smoother]") {
  const std::vector<double> z{3.1, 2.7, 3.4, 2.9, 3.3, 2.5, 3.0, 3.6};
  auto steps = filter_constant(z, 0.5);
  // Filtered: step k holds the mean of the first k + 1 readings.
  CHECK(steps[2].mean(0) == Approx(mean_of(z, 0, 3)));
  rts_smooth(steps);
  for (const auto& st : steps) {
    CHECK(st.mean(0) == Approx(mean_of(z, 0, z.size())));
    CHECK(st.cov(0, 0) == Approx(0.25 / double(z.size())));  // σ²/n everywhere
  }
  // A restart at step 5: the two runs are smoothed apart.
  auto split = filter_constant(z, 0.5, {5});
  rts_smooth(split);
  for (int k = 0; k < 5; ++k) CHECK(split[size_t(k)].mean(0) == Approx(mean_of(z, 0, 5)));
  for (int k = 5; k < 8; ++k) CHECK(split[size_t(k)].mean(0) == Approx(mean_of(z, 5, 8)));
}

TEST_CASE("smoother: the ground filter's pass, smoothed, beats the filter on the range rate", "[track][smoother][ground]") {
  // A car passing 2.6 m away at 11 m/s, 10 fps; range σ 0.1 m + 5 %, azimuth σ 0.01 rad.
  const double vx = 11, y0 = 2.6, dt = 0.1;
  std::mt19937 rng(11);
  std::normal_distribution<double> n01(0, 1);
  GroundKalman kf({1.0, 10.0, 9.21, 3});
  GroundState s;
  std::vector<FilterStep<4>> steps;
  std::vector<double> truth_rate;
  double filtered_err = 0;
  for (int f = 0; f <= 55; ++f) {
    const double x = -30 + vx * dt * f, r = std::hypot(x, y0), phi = std::atan2(y0, x), sr = 0.1 + 0.05 * r;
    FilterStep<4> st;
    st.frame = f, st.start = f == 0;
    st.f(0, 2) = st.f(1, 3) = dt;
    if (f) kf.predict(s, dt);
    st.pred_mean = s.mean, st.pred_cov = s.cov;
    kf.update(s, PolarMeasurement{r + sr * n01(rng), phi + 0.01 * n01(rng), sr, 0.01});
    if (f == 0) st.pred_mean = s.mean, st.pred_cov = s.cov;
    st.mean = s.mean, st.cov = s.cov;
    steps.push_back(st);
    truth_rate.push_back(x * vx / r);
    filtered_err += std::abs(range_rate(s) - truth_rate.back());
  }
  rts_smooth(steps);
  double smoothed_err = 0, sigma_ratio = 0;
  for (size_t k = 0; k < steps.size(); ++k) {
    GroundState g;
    g.mean = steps[k].mean, g.cov = steps[k].cov, g.initialised = true;
    smoothed_err += std::abs(range_rate(g) - truth_rate[k]);
    sigma_ratio += std::sqrt(steps[k].cov(2, 2));
  }
  const double n = double(steps.size());
  CHECK(smoothed_err / n < 0.5 * filtered_err / n);
  CHECK(smoothed_err / n < 0.6);  // m/s, through a swing from −10 to +10 m/s
  // At the first step the smoothed velocity knows the whole pass (the filtered one knew nothing).
  CHECK(steps[0].mean(2) == Approx(vx).margin(1.0));
  CHECK(sigma_ratio / n < 1.0);
}

TEST_CASE("smoother: the tracker's offline pass through a calibrated camera", "[track][smoother][tracker]") {
  // A level equidistant camera 2 m up; an object walks along y = 4 m from
  // x = 10 m to x = −8 m at 3 m/s; its distance is read with 8 % noise.
  const geometry::Camera cam(geometry::Lens::equidistant(100), 256, 256, 512, 512, geometry::Pose{2.0});
  auto run = [&](bool smooth) {
    TrackerOptions o = TrackerOptions::from_config(Config::defaults({"track.filter=ground"}));
    o.smooth = smooth;
    ByteTracker t(o, 10, cam);
    std::mt19937 rng(3);
    std::normal_distribution<double> n01(0, 1);
    std::vector<std::vector<TrackOutput>> frames;
    for (int f = 0; f < 60; ++f) {
      const double x = 10 - 0.3 * f;
      const auto px = cam.world_to_pixel(Eigen::Vector3d(x, 4, 2));
      REQUIRE(px);
      eval::Detection d;
      d.x1 = float(px->x()) - 12, d.y1 = float(px->y()) - 12, d.x2 = d.x1 + 24, d.y2 = d.y1 + 24;
      d.score = 0.9f;
      d.distance = float(std::hypot(x, 4.0) * (1 + 0.08 * n01(rng)));
      frames.push_back(t.update({d}));
    }
    t.smooth_tracks();
    double err = 0, rate_err = 0;
    int n = 0;
    for (size_t k = 0; k < frames.size(); ++k) {
      t.smoothed(frames[k], int(k) + 1);
      if (frames[k].empty()) continue;
      const double x = 10 - 0.3 * double(k), r = std::hypot(x, 4.0);
      err += std::abs(frames[k][0].distance - r);
      rate_err += std::abs(frames[k][0].range_rate - x * -3 / r);
      ++n;
    }
    REQUIRE(n > 50);
    return std::make_pair(err / n, rate_err / n);
  };
  const auto [online, online_rate] = run(false);
  const auto [offline, offline_rate] = run(true);
  CHECK(offline < online);
  CHECK(offline_rate < 0.5 * online_rate);
  CHECK(offline_rate < 0.3);
  CHECK(TrackerOptions::from_config(Config::defaults({"track.smooth=true"})).smooth);
  CHECK_FALSE(TrackerOptions::from_config(Config::defaults({})).smooth);
}
