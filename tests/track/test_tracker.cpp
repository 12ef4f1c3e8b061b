// The track filters against hand-computed steps, and the tracker's
// association on constructed frames: crossing objects, an occluded object
// found again within the buffer, a low-score detection kept by the second
// stage, and the range filter on a noisy approach.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "omnidist/core/config.hpp"
#include "omnidist/track/byte_tracker.hpp"
#include "omnidist/track/kalman.hpp"

using namespace omnidist;
using namespace omnidist::track;

namespace {

eval::Detection det(float cx, float cy, float w, float h, float score, float distance = -1) {
  eval::Detection d;
  d.x1 = cx - w / 2, d.y1 = cy - h / 2, d.x2 = cx + w / 2, d.y2 = cy + h / 2;
  d.score = score;
  d.distance = distance;
  return d;
}

const TrackOutput* find_at(const std::vector<TrackOutput>& ts, float cx, float tol = 15) {
  for (const auto& t : ts)
    if (std::abs(0.5f * (t.x1 + t.x2) - cx) < tol) return &t;
  return nullptr;
}

}  // namespace

TEST_CASE("box Kalman filter: one predict and one update by hand", "[track][kalman]") {
  BoxKalman kf;
  auto s = kf.initiate(Vec4(100, 50, 0.5, 40));
  // Initial σ: 2·h/20 = 4 px on the position, 10·h/160 = 2.5 px/frame on its velocity.
  CHECK(s.cov(0, 0) == Approx(16));
  CHECK(s.cov(4, 4) == Approx(6.25));
  kf.predict(s);
  // P' = F P Fᵀ + Q: 16 + 6.25 + (h/20)² = 26.25; cov(x, vx) = 6.25; vx: 6.25 + (h/160)².
  CHECK(s.cov(0, 0) == Approx(26.25));
  CHECK(s.cov(0, 4) == Approx(6.25));
  CHECK(s.cov(4, 4) == Approx(6.3125));
  CHECK(s.mean(0) == Approx(100));
  kf.update(s, Vec4(104, 50, 0.5, 40));
  // S = 26.25 + (h/20)² = 30.25; x += 4·26.25/30.25; vx = 4·6.25/30.25; P_xx = 26.25·(1 − 26.25/30.25).
  CHECK(s.mean(0) == Approx(100 + 4 * 26.25 / 30.25));
  CHECK(s.mean(4) == Approx(4 * 6.25 / 30.25));
  CHECK(s.cov(0, 0) == Approx(26.25 * 4 / 30.25));
  CHECK(s.mean(1) == Approx(50));
}

TEST_CASE("range Kalman filter: constant velocity with white acceleration, by hand", "[track][kalman]") {
  RangeKalman kf(RangeKalmanOptions{2.0, 3.0});
  RangeState s;
  kf.initiate(s, 10, 1);
  CHECK(s.cov(1, 1) == Approx(9));
  kf.predict(s, 0.1);
  // F P Fᵀ = [[1 + 0.01·9, 0.9], [0.9, 9]]; Q = 4·[[dt⁴/4, dt³/2], [dt³/2, dt²]].
  CHECK(s.cov(0, 0) == Approx(1.09 + 1e-4));
  CHECK(s.cov(0, 1) == Approx(0.9 + 2e-3));
  CHECK(s.cov(1, 1) == Approx(9 + 4e-2));
  kf.update(s, 9.5, 1);
  const double sv = 1.0901 + 1, k0 = 1.0901 / sv, k1 = 0.902 / sv;
  CHECK(s.mean(0) == Approx(10 - 0.5 * k0));
  CHECK(s.mean(1) == Approx(-0.5 * k1));
  CHECK(s.cov(0, 0) == Approx(1.0901 * (1 - k0)));
}

TEST_CASE("tracker: crossing objects keep their ids", "[track][tracker]") {
  ByteTracker t(TrackerOptions{}, 30);
  int a_id = -1, b_id = -1;
  for (int f = 0; f < 30; ++f) {
    // A moves right and B left, 8 px a frame, on rows 20 px apart: they cross at frame 15.
    const float ax = 80 + 8.0f * f, bx = 320 - 8.0f * f;
    auto out = t.update({det(ax, 100, 40, 60, 0.9f), det(bx, 120, 40, 60, 0.85f)});
    if (f == 0) {
      REQUIRE(out.size() == 2);
      a_id = find_at(out, ax)->id;
      b_id = find_at(out, bx)->id;
      CHECK(a_id != b_id);
    } else if (std::abs(ax - bx) > 40) {  // apart: each id where its object is
      INFO("frame " << f);
      REQUIRE(find_at(out, ax));
      REQUIRE(find_at(out, bx));
      CHECK(find_at(out, ax)->id == a_id);
      CHECK(find_at(out, bx)->id == b_id);
    }
  }
}

TEST_CASE("tracker: an occluded object is found again within the buffer", "[track][tracker]") {
  TrackerOptions o;
  o.buffer = 30;
  ByteTracker t(o, 30);  // 30 frames lost at 30 fps
  int id = -1;
  for (int f = 0; f < 25; ++f) {
    const float x = 100 + 3.0f * f;
    std::vector<eval::Detection> dets;
    if (f < 5 || f >= 15) dets.push_back(det(x, 100, 40, 60, 0.9f));  // hidden for 10 frames
    const auto out = t.update(dets);
    if (f == 0) id = out.at(0).id;
    if (f >= 5 && f < 15) CHECK(out.empty());  // a lost track is not output
    if (f >= 15) {
      REQUIRE(out.size() == 1);
      CHECK(out[0].id == id);
    }
  }
  // Hidden longer than the buffer: a new id.
  ByteTracker short_buffer([] {
    TrackerOptions s;
    s.buffer = 3;
    return s;
  }(), 30);
  int first = short_buffer.update({det(100, 100, 40, 60, 0.9f)}).at(0).id;
  for (int f = 0; f < 6; ++f) short_buffer.update({});
  short_buffer.update({det(100, 100, 40, 60, 0.9f)});
  const auto again = short_buffer.update({det(100, 100, 40, 60, 0.9f)});
  REQUIRE(again.size() == 1);
  CHECK(again[0].id != first);
}

TEST_CASE("tracker: the second stage keeps a track on a low-score detection", "[track][tracker]") {
  ByteTracker t(TrackerOptions{}, 30);
  int id = t.update({det(100, 100, 40, 60, 0.9f)}).at(0).id;
  t.update({det(102, 100, 40, 60, 0.9f)});
  // Partly occluded: the detector is unsure (0.3: below high_thresh 0.5, above low_thresh 0.1).
  auto out = t.update({det(104, 100, 40, 60, 0.3f)});
  REQUIRE(out.size() == 1);
  CHECK(out[0].id == id);
  CHECK(out[0].score == Approx(0.3f));
  // A low-score detection alone starts nothing; one at 0.55 (below new_track_thresh 0.6) neither.
  ByteTracker u(TrackerOptions{}, 30);
  CHECK(u.update({det(100, 100, 40, 60, 0.3f)}).empty());
  CHECK(u.update({det(100, 100, 40, 60, 0.55f)}).empty());
  CHECK(u.held() == 0);
}

TEST_CASE("tracker: a track's range and range rate from noisy per-frame distances", "[track][tracker][range]") {
  ByteTracker t(TrackerOptions{}, 10);  // 10 fps
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.5);
  double raw_err = 0, filt_err = 0;
  int n = 0;
  float rate = 0;
  for (int f = 0; f < 80; ++f) {
    const double d = 40 - 2.0 * f / 10.0;  // approaching at 2 m/s
    const auto out = t.update({det(200 + f, 150, 40, 60, 0.9f, float(d + noise(rng)))});
    REQUIRE(out.size() == 1);
    if (f >= 30) {  // after the filter has settled
      raw_err += std::abs(out[0].measured_distance - d);
      filt_err += std::abs(out[0].distance - d);
      ++n;
    }
    rate = out[0].range_rate;
  }
  CHECK(rate == Approx(-2.0).margin(0.3));
  CHECK(filt_err / n < 0.7 * raw_err / n);  // smoothing lowers the error
}

TEST_CASE("tracker: time passes for the range of a track not yet confirmed", "[track][tracker][range]") {
  ByteTracker t(TrackerOptions{}, 10);
  t.update({});  // the object appears in frame 2: its track waits for a second detection
  CHECK(t.update({det(100, 100, 40, 60, 0.9f, 30.0f)}).empty());
  const auto out = t.update({det(100, 100, 40, 60, 0.9f, 29.0f)});  // closing at 10 m/s
  REQUIRE(out.size() == 1);
  // The second reading came 0.1 s after the first: the filter sees the
  // approach, as much as for a track confirmed in its first frame.
  CHECK(out[0].range_rate < -0.05f);
  ByteTracker first(TrackerOptions{}, 10);
  first.update({det(100, 100, 40, 60, 0.9f, 30.0f)});
  const auto ref = first.update({det(100, 100, 40, 60, 0.9f, 29.0f)});
  REQUIRE(ref.size() == 1);
  CHECK(out[0].range_rate == Approx(ref[0].range_rate));
  CHECK(out[0].distance == Approx(ref[0].distance));
}

TEST_CASE("tracker: a detection's own distance sigma is the range filter's measurement noise",
          "[track][tracker][range]") {
  // Two frames; the first sets the range at 30 m with the detection's σ, the
  // second reads 28 m. The filtered range after the update is exactly the
  // Kalman filter's with those σ: RangeKalman by hand, as the tracker runs it.
  auto run = [](float sigma1, float sigma2) {
    ByteTracker t(TrackerOptions{}, 10);
    auto a = det(100, 100, 40, 60, 0.9f, 30.0f), b = det(100, 100, 40, 60, 0.9f, 28.0f);
    a.distance_sigma = sigma1, b.distance_sigma = sigma2;
    t.update({a});
    const auto out = t.update({b});
    REQUIRE(out.size() == 1);
    return out[0];
  };
  auto expected = [](double s1, double s2) {
    const TrackerOptions o;
    RangeKalman kf(o.range);
    RangeState s;
    kf.initiate(s, 30, s1);
    kf.predict(s, 0.1);
    kf.update(s, 28, s2);
    return s;
  };
  const auto sure = run(2.0f, 0.2f), unsure = run(0.2f, 2.0f);
  CHECK(sure.distance == Approx(expected(2.0, 0.2).mean(0)).epsilon(1e-5));
  CHECK(unsure.distance == Approx(expected(0.2, 2.0).mean(0)).epsilon(1e-5));
  CHECK(sure.distance < 28.5f);   // a sure reading moves the range most of the way
  CHECK(unsure.distance > 29.5f); // an unsure one hardly
  // Without a σ the setting applies: (range_sigma + rel·d) / score, d the
  // track's predicted range (30 m: the range rate starts at 0), not the 28 m read.
  const TrackerOptions o;
  ByteTracker t(o, 10);
  t.update({det(100, 100, 40, 60, 0.9f, 30.0f)});
  const auto out = t.update({det(100, 100, 40, 60, 0.9f, 28.0f)});
  REQUIRE(out.size() == 1);
  const double s1 = (o.range_sigma + o.range_sigma_rel * 30) / 0.9, s2 = s1;
  CHECK(out[0].distance == Approx(expected(s1, s2).mean(0)).epsilon(1e-5));
}

TEST_CASE("tracker: readings scattered symmetrically about a fixed range are filtered without bias",
          "[track][tracker][range]") {
  // 20 m, σ 15 % of it: with the noise taken from the measured range the low
  // readings would weigh more and the filtered range would settle ~0.2 m
  // short; from the predicted range the mean stays at the truth.
  TrackerOptions o;
  o.range_sigma = 0;
  o.range_sigma_rel = 0.15;
  ByteTracker t(o, 10);
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0, 3.0);
  double sum = 0;
  int n = 0;
  for (int f = 0; f < 3000; ++f) {
    const auto out = t.update({det(100, 100, 40, 60, 1.0f, float(20 + noise(rng)))});
    REQUIRE(out.size() == 1);
    if (f >= 100) sum += out[0].distance, ++n;
  }
  CHECK(sum / n == Approx(20).margin(0.08));
}

TEST_CASE("tracker: new_track_thresh follows high_thresh unless set", "[track][tracker]") {
  auto birth = [](std::vector<std::string> over) {
    return TrackerOptions::from_config(Config::defaults(std::move(over))).new_track_thresh;
  };
  CHECK(birth({}) == Approx(0.6));  // ByteTrack: det_thresh = track_thresh + 0.1
  CHECK(birth({"track.high_thresh=0.3"}) == Approx(0.4));
  CHECK(birth({"track.high_thresh=0.95"}) == Approx(1.0));
  CHECK(birth({"track.high_thresh=0.3", "track.new_track_thresh=0.7"}) == Approx(0.7));
  CHECK_THROWS_WITH(birth({"track.new_track_thresh=-0.5"}), Catch::Contains("track.new_track_thresh"));
}
