#include "omnidist/track/byte_tracker.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/track/linear_assignment.hpp"

namespace omnidist::track {

namespace {

Vec4 measurement(const eval::Detection& d) {
  const double w = d.x2 - d.x1, h = std::max(1e-3f, d.y2 - d.y1);
  return Vec4(0.5 * (d.x1 + d.x2), 0.5 * (d.y1 + d.y2), w / h, h);
}

// The box of a state, as corners.
std::array<double, 4> corners(const BoxState& s) {
  const double h = s.mean(3), w = s.mean(2) * h;
  return {s.mean(0) - w / 2, s.mean(1) - h / 2, s.mean(0) + w / 2, s.mean(1) + h / 2};
}

double iou(const BoxState& s, const eval::Detection& d) {
  const auto b = corners(s);
  return eval::box_iou(b[0], b[1], b[2], b[3], d.x1, d.y1, d.x2, d.y2);
}

}  // namespace

TrackerOptions TrackerOptions::from_config(const Config& cfg) {
  TrackerOptions o;
  o.high_thresh = cfg.get<double>("track.high_thresh");
  o.low_thresh = cfg.get<double>("track.low_thresh");
  o.new_track_thresh = cfg.get<double>("track.new_track_thresh");
  o.match_thresh = cfg.get<double>("track.match_thresh");
  o.buffer = cfg.get<int>("track.buffer");
  o.fuse_score = cfg.get<bool>("track.fuse_score");
  o.range_sigma = cfg.get<double>("track.range_sigma");
  o.range_sigma_rel = cfg.get<double>("track.range_sigma_rel");
  o.range.accel_sigma = cfg.get<double>("track.range_accel");
  o.range.velocity_sigma = cfg.get<double>("track.range_velocity_sigma");
  if (!(o.low_thresh < o.high_thresh))
    throw ConfigError("track.low_thresh", "must be below track.high_thresh (" + std::to_string(o.high_thresh) + ")");
  return o;
}

// The range filter's measurement σ (m): the detector's own calibrated σ when it
// has a distance-scale head (eval::Detection::distance_sigma), else the
// track.range_sigma(+_rel) setting divided by the score.
double ByteTracker::range_measurement_sigma(const eval::Detection& d) const {
  if (d.distance_sigma > 0) return std::max(1e-3, double(d.distance_sigma));
  return (opt_.range_sigma + opt_.range_sigma_rel * d.distance) / std::max(0.1f, d.score);
}

ByteTracker::ByteTracker(TrackerOptions opt, double fps)
    : opt_(opt), fps_(fps), max_lost_(static_cast<int>(fps / 30.0 * opt.buffer)), range_kf_(opt.range) {
  OD_CHECK(fps > 0, "tracker: fps must be > 0, got ", fps);
}

void ByteTracker::predict_all() {
  for (auto& t : tracks_) {
    if (t.status == TrackStatus::kRemoved) continue;
    // Time passes for every range; the box of an unconfirmed track is not
    // predicted (as ByteTrack: it is matched where it was born).
    range_kf_.predict(t.range, 1.0 / fps_);
    if (t.status == TrackStatus::kTracked && !t.activated) continue;
    if (t.status != TrackStatus::kTracked) t.box.mean(7) = 0;  // a lost track keeps its height
    box_kf_.predict(t.box);
  }
}

// Minimum-cost matching of tracks × detections (1 − IoU, or 1 − IoU·score)
// below `limit`; matched indices leave `tracks` and `dets`.
void ByteTracker::match(std::vector<int>& tracks, std::vector<int>& dets, const std::vector<eval::Detection>& all,
                        double limit, bool fuse, std::vector<std::pair<int, int>>& pairs) const {
  pairs.clear();
  const int r = static_cast<int>(tracks.size()), c = static_cast<int>(dets.size());
  if (r == 0 || c == 0) return;
  std::vector<double> cost(size_t(r) * c);
  for (int i = 0; i < r; ++i)
    for (int j = 0; j < c; ++j) {
      const auto& d = all[size_t(dets[j])];
      const double sim = iou(tracks_[size_t(tracks[i])].box, d);
      cost[size_t(i) * c + j] = 1.0 - (fuse ? sim * d.score : sim);
    }
  const std::vector<int> col = linear_assignment(cost, r, c, limit);
  std::vector<int> left_t, used(size_t(c), 0);
  for (int i = 0; i < r; ++i) {
    if (col[size_t(i)] >= 0) {
      pairs.emplace_back(tracks[size_t(i)], dets[size_t(col[size_t(i)])]);
      used[size_t(col[size_t(i)])] = 1;
    } else {
      left_t.push_back(tracks[size_t(i)]);
    }
  }
  std::vector<int> left_d;
  for (int j = 0; j < c; ++j)
    if (!used[size_t(j)]) left_d.push_back(dets[size_t(j)]);
  tracks = std::move(left_t);
  dets = std::move(left_d);
}

// A matched detection: the box and the range filters update; a lost track is found again.
void ByteTracker::apply(Track& t, const eval::Detection& d) {
  box_kf_.update(t.box, measurement(d));
  t.length = t.status == TrackStatus::kTracked ? t.length + 1 : 0;
  t.status = TrackStatus::kTracked;
  t.activated = true;
  t.end_frame = frame_;
  t.score = d.score;
  t.cls = d.cls;
  t.measured = d.distance;
  if (d.distance >= 0) range_kf_.update(t.range, d.distance, range_measurement_sigma(d));
}

void ByteTracker::start(const eval::Detection& d) {
  Track t;
  t.id = next_id_++;
  t.cls = d.cls;
  t.box = box_kf_.initiate(measurement(d));
  t.score = d.score;
  t.measured = d.distance;
  if (d.distance >= 0) range_kf_.initiate(t.range, d.distance, range_measurement_sigma(d));
  t.activated = frame_ == 1;  // later births wait for a second detection
  t.start_frame = t.end_frame = frame_;
  tracks_.push_back(t);
}

// A tracked and a lost track on the same object (IoU > 0.85): the younger
// goes. All pairs are found first, then dropped (as ByteTrack).
void ByteTracker::remove_duplicates() {
  std::vector<Track*> drop;
  for (auto& a : tracks_) {
    if (a.status != TrackStatus::kTracked) continue;
    for (auto& b : tracks_) {
      if (b.status != TrackStatus::kLost) continue;
      const auto bb = corners(b.box);
      eval::Detection db;
      db.x1 = float(bb[0]), db.y1 = float(bb[1]), db.x2 = float(bb[2]), db.y2 = float(bb[3]);
      if (iou(a.box, db) <= 0.85) continue;
      drop.push_back(a.end_frame - a.start_frame > b.end_frame - b.start_frame ? &b : &a);
    }
  }
  for (Track* t : drop) t->status = TrackStatus::kRemoved;
}

TrackOutput ByteTracker::output(const Track& t) const {
  TrackOutput o;
  o.id = t.id;
  o.cls = t.cls;
  const auto b = corners(t.box);
  o.x1 = float(b[0]), o.y1 = float(b[1]), o.x2 = float(b[2]), o.y2 = float(b[3]);
  o.score = t.score;
  if (t.range.initialised) {
    o.distance = float(std::max(0.0, t.range.mean(0)));
    o.range_rate = float(t.range.mean(1));
    o.range_sigma = float(std::sqrt(std::max(0.0, t.range.cov(0, 0))));
  }
  o.measured_distance = t.measured;
  o.age = frame_ - t.start_frame;
  return o;
}

std::vector<TrackOutput> ByteTracker::update(const std::vector<eval::Detection>& dets) {
  ++frame_;
  std::vector<int> high, low, pool, unconfirmed;
  // As ByteTrack (in the detections' float): high above high_thresh; the
  // second stage strictly between the two thresholds.
  const float hi = static_cast<float>(opt_.high_thresh), lo = static_cast<float>(opt_.low_thresh);
  for (int j = 0; j < int(dets.size()); ++j) {
    const float sc = dets[size_t(j)].score;
    if (sc > hi) high.push_back(j);
    else if (sc > lo && sc < hi) low.push_back(j);
  }
  for (int i = 0; i < int(tracks_.size()); ++i) {
    const auto& t = tracks_[size_t(i)];
    if (t.status == TrackStatus::kTracked && !t.activated) unconfirmed.push_back(i);
    else if (t.status != TrackStatus::kRemoved) pool.push_back(i);
  }
  predict_all();
  std::vector<std::pair<int, int>> pairs;
  // 1. high-score detections against tracked and lost tracks
  match(pool, high, dets, opt_.match_thresh, opt_.fuse_score, pairs);
  for (auto [t, d] : pairs) apply(tracks_[size_t(t)], dets[size_t(d)]);
  // 2. low-score detections against the tracks that were tracked
  std::vector<int> rest;
  for (int t : pool)
    if (tracks_[size_t(t)].status == TrackStatus::kTracked) rest.push_back(t);
  match(rest, low, dets, 0.5, false, pairs);
  for (auto [t, d] : pairs) apply(tracks_[size_t(t)], dets[size_t(d)]);
  std::vector<char> lost_now(tracks_.size(), 0);  // lost in this frame: not yet up for expiry
  for (int t : rest) tracks_[size_t(t)].status = TrackStatus::kLost, lost_now[size_t(t)] = 1;
  // 3. unconfirmed tracks take what is left of the high detections, or go
  match(unconfirmed, high, dets, 0.7, opt_.fuse_score, pairs);
  for (auto [t, d] : pairs) apply(tracks_[size_t(t)], dets[size_t(d)]);
  for (int t : unconfirmed) tracks_[size_t(t)].status = TrackStatus::kRemoved;
  // 4. births; 5. lost too long
  for (int d : high)
    if (dets[size_t(d)].score >= static_cast<float>(opt_.new_track_thresh)) start(dets[size_t(d)]);
  for (size_t i = 0; i < lost_now.size(); ++i) {
    Track& t = tracks_[i];
    if (t.status == TrackStatus::kLost && !lost_now[i] && frame_ - t.end_frame > max_lost_) t.status = TrackStatus::kRemoved;
  }
  remove_duplicates();
  tracks_.erase(std::remove_if(tracks_.begin(), tracks_.end(),
                               [](const Track& t) { return t.status == TrackStatus::kRemoved; }),
                tracks_.end());
  std::vector<TrackOutput> out;
  for (const auto& t : tracks_)
    if (t.status == TrackStatus::kTracked && t.activated) out.push_back(output(t));
  return out;
}

}  // namespace omnidist::track
