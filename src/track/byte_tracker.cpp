#include "omnidist/track/byte_tracker.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/geometry/foot_point.hpp"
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

// A per-class setting of class `cls`; -1 (the filter's own) past the list.
double per_class(const std::vector<double>& values, int cls) {
  return cls >= 0 && cls < int(values.size()) ? values[size_t(cls)] : -1.0;
}

// A filter's step of this frame after its prediction (track.smooth).
template <int N, class State>
void record_predicted(std::vector<FilterStep<N>>& steps, const State& s, const Eigen::Matrix<double, N, N>& f, int frame) {
  FilterStep<N> st;
  st.frame = frame, st.f = f;
  st.pred_mean = st.mean = s.mean;
  st.pred_cov = st.cov = s.cov;
  steps.push_back(st);
}

// ... and after its update; a state (re)initialised here starts a new run.
template <int N, class State>
void record_updated(std::vector<FilterStep<N>>& steps, const State& s, int frame, bool restarted) {
  const bool here = !steps.empty() && steps.back().frame == frame;
  if (restarted) {
    if (here) steps.pop_back();
    FilterStep<N> st;
    st.frame = frame, st.start = true;
    st.pred_mean = st.mean = s.mean;
    st.pred_cov = st.cov = s.cov;
    steps.push_back(st);
  } else if (here) {
    steps.back().mean = s.mean, steps.back().cov = s.cov;
  }
}

template <int N>
const FilterStep<N>* step_at(const std::vector<FilterStep<N>>& steps, int frame) {
  const auto it = std::lower_bound(steps.begin(), steps.end(), frame,
                                   [](const FilterStep<N>& st, int f) { return st.frame < f; });
  return it != steps.end() && it->frame == frame ? &*it : nullptr;
}

// The outputs derived from a distance filter's state.
void derive_ground(TrackOutput& o, const GroundState& g) {
  o.distance = float(ground_range(g));
  o.range_rate = float(range_rate(g));
  o.range_sigma = float(ground_range_sigma(g));
  o.bearing = float(bearing(g));
  o.bearing_rate = float(bearing_rate(g));
  const ClosestApproach c = closest_approach(g);
  o.cpa_distance = float(c.distance), o.cpa_time = float(c.time);
  o.ttc = float(time_to_collision(o.distance, o.range_rate));
}

void derive_range(TrackOutput& o, const RangeState& r) {
  o.distance = float(std::max(0.0, r.mean(0)));
  o.range_rate = float(r.mean(1));
  o.range_sigma = float(std::sqrt(std::max(0.0, r.cov(0, 0))));
  o.ttc = float(time_to_collision(o.distance, o.range_rate));
}

}  // namespace

TrackerOptions TrackerOptions::from_config(const Config& cfg) {
  TrackerOptions o;
  o.high_thresh = cfg.get<double>("track.high_thresh");
  o.low_thresh = cfg.get<double>("track.low_thresh");
  // As ByteTrack (det_thresh = track_thresh + 0.1) unless set: -1 = high_thresh + 0.1.
  const double birth = cfg.get<double>("track.new_track_thresh");
  if (birth != -1.0 && !(birth >= 0 && birth <= 1))
    throw ConfigError("track.new_track_thresh", "must be -1 (high_thresh + 0.1) or in [0, 1], got " + std::to_string(birth));
  o.new_track_thresh = birth == -1.0 ? std::min(1.0, o.high_thresh + 0.1) : birth;
  o.match_thresh = cfg.get<double>("track.match_thresh");
  o.buffer = cfg.get<int>("track.buffer");
  o.fuse_score = cfg.get<bool>("track.fuse_score");
  o.range_sigma = cfg.get<double>("track.range_sigma");
  o.range_sigma_rel = cfg.get<double>("track.range_sigma_rel");
  o.range.accel_sigma = cfg.get<double>("track.range_accel");
  o.range.velocity_sigma = cfg.get<double>("track.range_velocity_sigma");
  o.filter = cfg.get<std::string>("track.filter");
  if (o.filter != "auto" && o.filter != "ground" && o.filter != "range")
    throw ConfigError("track.filter", "must be auto, ground or range, got '" + o.filter + "'");
  o.ground.accel_sigma = cfg.get<double>("track.ground_accel");
  o.ground.velocity_sigma = cfg.get<double>("track.ground_velocity_sigma");
  o.ground.gate = cfg.get<double>("track.gate");
  o.ground.reset_after = cfg.get<int>("track.gate_reset");
  for (const char* key : {"track.ground_accel_per_class", "track.ground_velocity_sigma_per_class"}) {
    auto& v = std::string(key) == "track.ground_accel_per_class" ? o.ground_accel_per_class : o.ground_velocity_sigma_per_class;
    v = cfg.get<std::vector<double>>(key, {});
    for (double a : v)
      if (!(a > 0) || !std::isfinite(a)) throw ConfigError(key, "every value must be a number > 0, got " + std::to_string(a));
  }
  o.azimuth_sigma = cfg.get<double>("track.azimuth_sigma");
  o.azimuth_sigma_box = cfg.get<double>("track.azimuth_sigma_box");
  o.smooth = cfg.get<bool>("track.smooth");
  o.foot_range_classes = cfg.get<std::vector<int>>("track.foot_range_classes", {});
  for (int c : o.foot_range_classes)
    if (c < 0) throw ConfigError("track.foot_range_classes", "class indices must be >= 0, got " + std::to_string(c));
  o.foot_sigma_box = cfg.get<double>("track.foot_sigma_box");
  o.foot_sigma_rel = cfg.get<double>("track.foot_sigma_rel");
  if (!(o.foot_sigma_box > 0) || !(o.foot_sigma_rel >= 0))
    throw ConfigError("track.foot_sigma_box", "track.foot_sigma_box must be > 0 and track.foot_sigma_rel >= 0");
  if (!(o.low_thresh < o.high_thresh))
    throw ConfigError("track.low_thresh", "must be below track.high_thresh (" + std::to_string(o.high_thresh) + ")");
  return o;
}

// The range filter's measurement σ (m): the detector's own calibrated σ when it
// has a distance-scale head (eval::Detection::distance_sigma), else the
// track.range_sigma(+_rel) setting at `range` divided by the score. `range` is
// the track's predicted range, not the measured one: with the measured one a
// reading that comes out low would weigh more than one that comes out high,
// and the filtered range would settle short of the truth.
double ByteTracker::range_measurement_sigma(const eval::Detection& d, double range) const {
  if (d.distance_sigma > 0) return std::max(1e-3, double(d.distance_sigma));
  return (opt_.range_sigma + opt_.range_sigma_rel * std::max(0.0, range)) / std::max(0.1f, d.score);
}

ByteTracker::ByteTracker(TrackerOptions opt, double fps, std::optional<geometry::Camera> camera)
    : opt_(std::move(opt)),
      fps_(fps),
      max_lost_(static_cast<int>(fps / 30.0 * opt_.buffer)),
      range_kf_(opt_.range),
      ground_kf_(opt_.ground),
      camera_(std::move(camera)) {
  OD_CHECK(std::isfinite(fps) && fps > 0, "tracker: fps must be > 0, got ", fps);
  if (opt_.filter == "auto") opt_.filter = camera_ ? "ground" : "range";
  if (opt_.filter == "ground" && !camera_)
    throw ConfigError("track.filter",
                      "ground needs the camera's calibration (a dataset with one, --calibration, or a sequence's "
                      "calibration.yaml); use track.filter=range without one");
}

// A detection's ground distance and its foot point's azimuth (world frame)
// with their σ. The azimuth σ: azimuth_sigma plus azimuth_sigma_box times the
// box's size over the foot point's distance from the principal point (a box
// jittering by a fraction of its size turns its foot point by about that
// much), divided by the score as the range's; a box over the principal point
// (an object under the camera) says nothing about the azimuth.
PolarMeasurement ByteTracker::polar(const Track& t, const eval::Detection& d) const {
  const geometry::PixelBox b{d.x1, d.y1, d.x2, d.y2};
  const Eigen::Vector2d pp(camera_->cx(), camera_->cy());
  const bool under = b.contains(pp.x(), pp.y());
  const Eigen::Vector2d px = under ? Eigen::Vector2d(b.cx(), b.cy()) : geometry::foot_point(b, *camera_);
  PolarMeasurement z;
  const auto ray = camera_->pixel_to_ray(px);
  z.phi = ray ? std::atan2((*ray)(1), (*ray)(0)) : std::atan2(px.y() - pp.y(), px.x() - pp.x());
  const double size = std::sqrt(std::max(0.0, b.width() * b.height())), rho = std::max(1.0, (px - pp).norm());
  const double score = std::max(0.1f, d.score);
  z.sigma_phi = under ? M_PI : std::min(M_PI, (opt_.azimuth_sigma + opt_.azimuth_sigma_box * size / rho) / score);
  z.r = d.distance;
  z.sigma_r = range_measurement_sigma(d, t.ground.initialised ? ground_range(t.ground) : double(d.distance));
  if (!under) fuse_foot_range(z, d, px);
  return z;
}

// For the classes of track.foot_range_classes: the foot point's ground
// distance through the calibration, a second reading of the range
// independent of the detector's, weighted with the detector's by inverse
// variance. Its σ: how far that distance moves when the foot point moves by
// foot_sigma_box × the box's size along its radius (the ground distance grows
// fast towards the horizon, so far objects get little from it), plus
// foot_sigma_rel of it (the camera's height and the ground's evenness),
// divided by the score.
void ByteTracker::fuse_foot_range(PolarMeasurement& z, const eval::Detection& d, const Eigen::Vector2d& foot) const {
  const auto& fc = opt_.foot_range_classes;
  if (std::find(fc.begin(), fc.end(), d.cls) == fc.end()) return;
  const Eigen::Vector2d pp(camera_->cx(), camera_->cy()), radial = foot - pp;
  const double rho = radial.norm();
  const auto rg = camera_->ground_distance(foot);
  if (!rg || rho < 1) return;
  const double size = std::sqrt(std::max(0.0, double(d.x2 - d.x1) * double(d.y2 - d.y1)));
  const double step = std::min(opt_.foot_sigma_box * size, 0.9 * rho);
  const auto out = camera_->ground_distance(foot + step * radial / rho);
  const auto in = camera_->ground_distance(foot - step * radial / rho);
  if (!out || !in) return;  // towards the horizon: no reading
  const double sg = (0.5 * std::abs(*out - *in) + opt_.foot_sigma_rel * *rg) / std::max(0.1f, d.score);
  if (!(sg > 0) || !std::isfinite(sg)) return;
  const double wl = 1 / (z.sigma_r * z.sigma_r), wg = 1 / (sg * sg);
  z.r = (wl * z.r + wg * *rg) / (wl + wg);
  z.sigma_r = 1 / std::sqrt(wl + wg);
}

// The distance filter takes a matched detection's distance (if it has one).
void ByteTracker::measure(Track& t, const eval::Detection& d) {
  if (!(d.distance >= 0)) return;
  if (!ground()) {
    const bool fresh = !t.range.initialised;
    range_kf_.update(t.range, d.distance, range_measurement_sigma(d, fresh ? double(d.distance) : t.range.mean(0)));
    record_update(t, fresh);
    return;
  }
  const bool fresh = !t.ground.initialised;
  const GroundUpdate u = ground_kf_.update(t.ground, polar(t, d), per_class(opt_.ground_velocity_sigma_per_class, d.cls));
  gated_ += u.gated ? 1 : 0;
  gate_resets_ += u.reset ? 1 : 0;
  record_update(t, fresh || u.reset);
}

void ByteTracker::record_prediction(Track& t, double dt) {
  if (!opt_.smooth) return;
  if (ground() && t.ground.initialised) {
    Mat4g f = Mat4g::Identity();
    f(0, 2) = f(1, 3) = dt;
    record_predicted<4>(t.ground_steps, t.ground, f, frame_);
  } else if (!ground() && t.range.initialised) {
    Eigen::Matrix2d f;
    f << 1, dt, 0, 1;
    record_predicted<2>(t.range_steps, t.range, f, frame_);
  }
}

void ByteTracker::record_update(Track& t, bool restarted) {
  if (!opt_.smooth) return;
  if (ground()) record_updated<4>(t.ground_steps, t.ground, frame_, restarted);
  else record_updated<2>(t.range_steps, t.range, frame_, restarted);
}

void ByteTracker::smooth_tracks() {
  if (!opt_.smooth || smoothed_) return;
  for (auto& t : tracks_) history_[t.id] = History{std::move(t.ground_steps), std::move(t.range_steps)};
  for (auto& [id, h] : history_) {
    rts_smooth(h.ground);
    rts_smooth(h.range);
  }
  smoothed_ = true;
}

void ByteTracker::smoothed(std::vector<TrackOutput>& tracks, int frame) const {
  if (!smoothed_) return;
  for (auto& o : tracks) {
    const auto it = history_.find(o.id);
    if (it == history_.end()) continue;
    if (const auto* g = step_at(it->second.ground, frame)) {
      GroundState s;
      s.mean = g->mean, s.cov = g->cov, s.initialised = true;
      derive_ground(o, s);
    } else if (const auto* r = step_at(it->second.range, frame)) {
      RangeState s;
      s.mean = r->mean, s.cov = r->cov, s.initialised = true;
      derive_range(o, s);
    }
  }
}

void ByteTracker::predict_all() {
  for (auto& t : tracks_) {
    if (t.status == TrackStatus::kRemoved) continue;
    // Time passes for every range; the box of an unconfirmed track is not
    // predicted (as ByteTrack: it is matched where it was born).
    if (ground()) {
      ground_kf_.predict(t.ground, 1.0 / fps_, per_class(opt_.ground_accel_per_class, t.cls));
    } else {
      range_kf_.predict(t.range, 1.0 / fps_);
    }
    record_prediction(t, 1.0 / fps_);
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
  t.status = TrackStatus::kTracked;
  t.activated = true;
  t.end_frame = frame_;
  t.score = d.score;
  t.cls = d.cls;
  t.measured = d.distance;
  measure(t, d);
}

void ByteTracker::start(const eval::Detection& d) {
  Track t;
  t.id = next_id_++;
  t.cls = d.cls;
  t.box = box_kf_.initiate(measurement(d));
  t.score = d.score;
  t.measured = d.distance;
  measure(t, d);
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
  if (t.ground.initialised) derive_ground(o, t.ground);
  else if (t.range.initialised) derive_range(o, t.range);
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
  if (opt_.smooth)
    for (auto& t : tracks_)
      if (t.status == TrackStatus::kRemoved)
        history_[t.id] = History{std::move(t.ground_steps), std::move(t.range_steps)};
  tracks_.erase(std::remove_if(tracks_.begin(), tracks_.end(),
                               [](const Track& t) { return t.status == TrackStatus::kRemoved; }),
                tracks_.end());
  std::vector<TrackOutput> out;
  for (const auto& t : tracks_)
    if (t.status == TrackStatus::kTracked && t.activated) out.push_back(output(t));
  return out;
}

}  // namespace omnidist::track
