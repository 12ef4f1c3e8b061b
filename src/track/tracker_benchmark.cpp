#include "omnidist/track/tracker_benchmark.hpp"

#include <chrono>
#include <cmath>
#include <random>

#include "omnidist/core/error.hpp"
#include "omnidist/track/byte_tracker.hpp"

namespace omnidist::track {

TrackerBenchResult bench_tracker(int objects, int frames, int warmup) {
  OD_CHECK(objects >= 0 && frames > 0 && warmup >= 0, "bench --tracker: objects >= 0 and frames > 0");
  ByteTracker t(TrackerOptions{}, 30);
  std::mt19937 rng(0);
  std::normal_distribution<float> jitter(0, 1.5f);
  std::uniform_real_distribution<float> score(0.2f, 0.95f);
  const int side = std::max(1, static_cast<int>(std::ceil(std::sqrt(double(objects)))));
  std::vector<double> ms;
  double tracks = 0;
  for (int f = 0; f < warmup + frames; ++f) {
    std::vector<eval::Detection> dets;
    for (int i = 0; i < objects; ++i) {
      // A grid of 60 px cells; each object drifts 1 px a frame along its row.
      const float cx = 40 + 60.0f * (i % side) + 1.0f * f + jitter(rng), cy = 40 + 60.0f * (i / side) + jitter(rng);
      eval::Detection d;
      d.x1 = cx - 15, d.y1 = cy - 20, d.x2 = cx + 15, d.y2 = cy + 20;
      d.score = score(rng);
      d.distance = 5 + 0.1f * i + 0.01f * f;
      dets.push_back(d);
    }
    const auto t0 = std::chrono::steady_clock::now();
    const auto out = t.update(dets);
    const double e = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (f >= warmup) {
      ms.push_back(e);
      tracks += double(out.size());
    }
  }
  TrackerBenchResult r;
  r.per_frame = model::summarize(ms);
  r.objects = objects;
  r.frames = frames;
  r.mean_tracks = tracks / frames;
  return r;
}

}  // namespace omnidist::track
