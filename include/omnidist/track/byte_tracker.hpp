#pragma once
// A ByteTrack-style multi-object tracker with the distance in the track
// state. Per frame (ByteTrack, Zhang et al. 2022, yolox/tracker/byte_tracker.py):
//   1. every track's box Kalman filter predicts one frame (a lost track's
//      height velocity is zeroed first);
//   2. detections scoring above high_thresh are matched to the tracked and
//      lost tracks by IoU (cost 1 − IoU·score with fuse_score), minimum-cost
//      assignment below match_thresh;
//   3. the still-unmatched tracked tracks get the low-score detections
//      (low_thresh < score < high_thresh) at cost 1 − IoU below 0.5 — a
//      partly occluded object keeps its track; tracks left over are lost;
//   4. unconfirmed tracks (born last frame) take remaining high detections
//      below 0.7, or are removed;
//   5. a remaining high detection with score ≥ new_track_thresh starts a
//      track (confirmed at once on the first frame, else on its next match);
//   6. a lost track older than `buffer` frames (at 30 fps; scaled by the
//      frame rate) is removed; tracked/lost duplicates (IoU > 0.85) keep
//      the longer track.
// Deviations: IoU in continuous coordinates (ByteTrack's cython_bbox adds a
// pixel to each side); a removed track is gone at once (ByteTrack keeps it in
// its lost list for one more frame, where it can still be matched).
// On top of that, each track filters its distance: a constant-velocity
// Kalman filter on [range, range rate] in seconds (RangeKalman), updated
// with the matched detection's distance, its measurement σ = (range_sigma +
// range_sigma_rel · d) / max(score, 0.1): a less confident detection moves
// the range less. Association is class-agnostic (as ByteTrack); a track
// takes the class of its latest detection.
//
//   ByteTracker t(TrackerOptions::from_config(cfg), /*fps=*/10);
//   for (frame ...) { auto tracks = t.update(detections); ... }
#include <string>
#include <vector>

#include "omnidist/eval/detection.hpp"
#include "omnidist/track/kalman.hpp"

namespace omnidist {
class Config;
}

namespace omnidist::track {

struct TrackerOptions {
  double high_thresh = 0.5;       ///< track.high_thresh: first-stage detections (score above it)
  double low_thresh = 0.1;        ///< track.low_thresh: second-stage detections (above this, below high_thresh)
  double new_track_thresh = 0.6;  ///< track.new_track_thresh: a detection that may start a track
  double match_thresh = 0.8;      ///< track.match_thresh: first-stage cost limit
  int buffer = 30;                ///< track.buffer: frames (at 30 fps) a lost track is kept
  bool fuse_score = true;         ///< track.fuse_score: first-stage cost 1 − IoU·score
  double range_sigma = 0.3;       ///< track.range_sigma: distance measurement σ (m) at score 1
  double range_sigma_rel = 0.05;  ///< track.range_sigma_rel: plus this fraction of the distance
  RangeKalmanOptions range;       ///< track.range_accel (m/s²), track.range_velocity_sigma (m/s)
  /// The track.* keys; ConfigError naming a key out of range.
  static TrackerOptions from_config(const Config& cfg);
};

enum class TrackStatus { kTracked, kLost, kRemoved };

/// One track as the tracker returns it for a frame.
struct TrackOutput {
  int id = 0;                 ///< 1, 2, … in order of birth
  int cls = 0;
  float x1 = 0, y1 = 0, x2 = 0, y2 = 0;  ///< the filtered box (original pixels)
  float score = 0;            ///< of the latest matched detection
  float distance = -1;        ///< filtered range (m); < 0 when the detections carry none
  float range_rate = 0;       ///< m/s; < 0 approaching
  float range_sigma = 0;      ///< standard deviation of the filtered range (m)
  float measured_distance = -1;  ///< this frame's detection distance (the per-frame estimate)
  int age = 0;                ///< frames since birth
};

class ByteTracker {
 public:
  /// `fps`: frames per second of the source (scales `buffer` and the range filter's time step).
  ByteTracker(TrackerOptions opt, double fps);
  /// One frame's detections (any order) → the confirmed tracks matched in this frame.
  std::vector<TrackOutput> update(const std::vector<eval::Detection>& dets);
  int frame() const { return frame_; }
  /// Tracks currently held (tracked, lost, unconfirmed).
  size_t held() const { return tracks_.size(); }
  const TrackerOptions& options() const { return opt_; }

 private:
  struct Track {
    int id = 0, cls = 0;
    BoxState box;
    RangeState range;
    float score = 0, measured = -1;
    TrackStatus status = TrackStatus::kTracked;
    bool activated = false;
    int start_frame = 0, end_frame = 0, length = 0;
  };
  void predict_all();
  void match(std::vector<int>& tracks, std::vector<int>& dets, const std::vector<eval::Detection>& all,
             double limit, bool fuse, std::vector<std::pair<int, int>>& pairs) const;
  void apply(Track& t, const eval::Detection& d);
  void start(const eval::Detection& d);
  double range_measurement_sigma(const eval::Detection& d) const;
  void remove_duplicates();
  TrackOutput output(const Track& t) const;

  TrackerOptions opt_;
  double fps_;
  int max_lost_;
  int frame_ = 0, next_id_ = 1;
  BoxKalman box_kf_;
  RangeKalman range_kf_;
  std::vector<Track> tracks_;
};

}  // namespace omnidist::track
