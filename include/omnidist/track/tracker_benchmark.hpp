#pragma once
// The tracker's own cost per frame (`omnidist bench --tracker N`): N objects
// moving on a grid with jittered boxes, scores and distances, some of them
// low-score, through ByteTracker::update, timed per frame after a warm-up.
#include "omnidist/model/benchmark.hpp"

namespace omnidist::track {

struct TrackerBenchResult {
  model::Timing per_frame;  ///< ms per update
  int objects = 0, frames = 0;
  double mean_tracks = 0;   ///< tracks output per frame
};

TrackerBenchResult bench_tracker(int objects, int frames = 200, int warmup = 20);

}  // namespace omnidist::track
