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
// On top of that, each track filters its distance (track.filter), in seconds:
//  - ground: its position and velocity on the ground plane (GroundKalman,
//    track/ground_filter.hpp) from the detection's distance and its foot
//    point's azimuth through the camera, with a validation gate; the range,
//    range rate, bearing, closest approach and time to collision derive from it;
//  - range: a constant-velocity filter on [range, range rate] (RangeKalman).
// The distance's measurement σ is the detection's own (a calibrated
// distance-scale head) or (range_sigma + range_sigma_rel · d̂) / max(score,
// 0.1), d̂ the track's predicted range: a less confident detection moves the
// range less. Association is class-agnostic (as ByteTrack); a track takes the
// class of its latest detection.
//
//   ByteTracker t(TrackerOptions::from_config(cfg), /*fps=*/10, calibration.camera());
//   for (frame ...) { auto tracks = t.update(detections); ... }
#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "omnidist/eval/detection.hpp"
#include "omnidist/geometry/camera.hpp"
#include "omnidist/track/ground_filter.hpp"
#include "omnidist/track/kalman.hpp"
#include "omnidist/track/smoother.hpp"

namespace omnidist {
class Config;
}

namespace omnidist::track {

struct TrackerOptions {
  double high_thresh = 0.5;       ///< track.high_thresh: first-stage detections (score above it)
  double low_thresh = 0.1;        ///< track.low_thresh: second-stage detections (above this, below high_thresh)
  double new_track_thresh = 0.6;  ///< track.new_track_thresh: a detection that may start a track (-1 in the config: high_thresh + 0.1)
  double match_thresh = 0.8;      ///< track.match_thresh: first-stage cost limit
  int buffer = 30;                ///< track.buffer: frames (at 30 fps) a lost track is kept
  bool fuse_score = true;         ///< track.fuse_score: first-stage cost 1 − IoU·score
  double range_sigma = 0.3;       ///< track.range_sigma: distance measurement σ (m) at score 1
  double range_sigma_rel = 0.05;  ///< track.range_sigma_rel: plus this fraction of the distance
  RangeKalmanOptions range;       ///< track.range_accel (m/s²), track.range_velocity_sigma (m/s)
  /// track.filter: ground | range | auto (ground when the tracker is given a camera, else range).
  std::string filter = "auto";
  GroundKalmanOptions ground;     ///< track.ground_accel, ground_velocity_sigma, gate, gate_reset
  std::vector<double> ground_accel_per_class;  ///< track.ground_accel_per_class: by class index
  std::vector<double> ground_velocity_sigma_per_class;  ///< track.ground_velocity_sigma_per_class: by class index
  double azimuth_sigma = 0.01;    ///< track.azimuth_sigma: azimuth σ (rad) at score 1 ...
  double azimuth_sigma_box = 0.05;  ///< ... plus this × box size / the foot point's pixel radius
  /// track.foot_range_classes: classes whose range measurement also takes the
  /// foot point's ground distance through the calibration (the geometric
  /// baseline's), fused by inverse variance with the detection's distance;
  /// σ = (half the change of that distance when the foot point moves
  /// ±foot_sigma_box × box size along its radius + foot_sigma_rel × it) / score.
  std::vector<int> foot_range_classes;
  double foot_sigma_box = 0.05;   ///< track.foot_sigma_box
  double foot_sigma_rel = 0.08;   ///< track.foot_sigma_rel
  /// track.smooth: record every track's distance filter for the offline smoother
  /// (smooth_tracks after the last frame); the online outputs are unchanged.
  bool smooth = false;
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
  // The ground filter's (NaN with the range filter, or without a distance):
  float bearing = NAN;        ///< rad, the world frame's atan2(y, x)
  float bearing_rate = NAN;   ///< rad/s
  float cpa_distance = NAN;   ///< closest-approach distance (m) of the current motion
  float cpa_time = NAN;       ///< s until then (0: not closing in)
  /// Time to collision r / −ṙ (s) while the range closes; +inf otherwise, NaN without a distance.
  float ttc = NAN;
};

class ByteTracker {
 public:
  /// `fps`: frames per second of the source (scales `buffer` and the filters' time step).
  /// `camera`: the calibration's, for the ground filter's azimuths (track.filter ground
  /// without one is a ConfigError).
  ByteTracker(TrackerOptions opt, double fps, std::optional<geometry::Camera> camera = std::nullopt);
  /// One frame's detections (any order) → the confirmed tracks matched in this frame.
  std::vector<TrackOutput> update(const std::vector<eval::Detection>& dets);
  int frame() const { return frame_; }
  /// Tracks currently held (tracked, lost, unconfirmed).
  size_t held() const { return tracks_.size(); }
  const TrackerOptions& options() const { return opt_; }
  /// The filter in use: "ground" or "range".
  const std::string& filter() const { return opt_.filter; }
  /// Measurements outside the ground filter's gate so far (updated less), and track restarts.
  long gated() const { return gated_; }
  long gate_resets() const { return gate_resets_; }

  /// Offline (track.smooth): after the last frame, the Rauch–Tung–Striebel
  /// backward pass over every track's recorded distance filter
  /// (track/smoother.hpp). Then `smoothed` re-derives the distance, its σ, the
  /// range rate, bearing, closest approach and time to collision of the outputs
  /// of tracker frame `frame` (frame() after the update that returned them)
  /// from the smoothed states: estimates that use the measurements after them
  /// as well. Without track.smooth both do nothing.
  void smooth_tracks();
  void smoothed(std::vector<TrackOutput>& tracks, int frame) const;

 private:
  struct Track {
    int id = 0, cls = 0;
    BoxState box;
    RangeState range;
    GroundState ground;
    float score = 0, measured = -1;
    TrackStatus status = TrackStatus::kTracked;
    bool activated = false;
    int start_frame = 0, end_frame = 0;
    // track.smooth: one step per frame of each distance filter.
    std::vector<FilterStep<4>> ground_steps;
    std::vector<FilterStep<2>> range_steps;
  };
  struct History {
    std::vector<FilterStep<4>> ground;
    std::vector<FilterStep<2>> range;
  };
  void predict_all();
  void match(std::vector<int>& tracks, std::vector<int>& dets, const std::vector<eval::Detection>& all,
             double limit, bool fuse, std::vector<std::pair<int, int>>& pairs) const;
  void apply(Track& t, const eval::Detection& d);
  void start(const eval::Detection& d);
  double range_measurement_sigma(const eval::Detection& d, double range) const;
  bool ground() const { return opt_.filter == "ground"; }
  PolarMeasurement polar(const Track& t, const eval::Detection& d) const;
  void fuse_foot_range(PolarMeasurement& z, const eval::Detection& d, const Eigen::Vector2d& foot) const;
  void measure(Track& t, const eval::Detection& d);
  void record_prediction(Track& t, double dt);
  void record_update(Track& t, bool restarted);
  void remove_duplicates();
  TrackOutput output(const Track& t) const;

  TrackerOptions opt_;
  double fps_;
  int max_lost_;
  int frame_ = 0, next_id_ = 1;
  BoxKalman box_kf_;
  RangeKalman range_kf_;
  GroundKalman ground_kf_;
  std::optional<geometry::Camera> camera_;
  long gated_ = 0, gate_resets_ = 0;
  std::vector<Track> tracks_;
  std::map<int, History> history_;  ///< track.smooth: removed tracks' filters, then all smoothed, by id
  bool smoothed_ = false;
};

}  // namespace omnidist::track
