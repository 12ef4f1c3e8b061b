// The public Tracker: the engine's ByteTracker (track/byte_tracker.hpp, its
// only use in the API) stepped by time as `omnidist track` steps it
// (engine/track_source.cpp): missing frames pass empty, a repeated time is
// skipped, tracks under track.min_box_area are left out. No camera: the
// range filter (track.filter auto or range; ground needs a calibration).
#include "omnidist/api/tracker.hpp"

#include <cmath>

#include "conversion.hpp"
#include "detector_impl.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/track/byte_tracker.hpp"

namespace omnidist {

namespace {

Track to_track(const track::TrackOutput& t, const std::vector<std::string>& names) {
  Track o;
  o.id = t.id;
  o.cls = t.cls;
  if (!names.empty()) o.name = api::class_name(t.cls, names);
  o.box = {t.x1, t.y1, t.x2, t.y2};
  o.score = t.score;
  if (t.distance >= 0) o.distance = t.distance;
  o.range_rate = t.range_rate;
  o.range_sigma = t.range_sigma;
  if (t.measured_distance >= 0) o.measured_distance = t.measured_distance;
  o.age = t.age;
  return o;
}

// The frame rate: the option's, else track.fps, else 10.
double resolve_fps(const Config& cfg, double option) {
  if (!std::isfinite(option) || option < 0) throw Error("TrackerOptions.fps must be a number >= 0 (0: track.fps)");
  if (option > 0) return option;
  const double setting = cfg.get<double>("track.fps");
  return setting > 0 ? setting : 10.0;
}

// The library's Tracker answers frame by frame: the offline smoother, which
// needs the whole sequence first, is `omnidist track`'s.
track::TrackerOptions online_options(const Config& cfg) {
  track::TrackerOptions o = track::TrackerOptions::from_config(cfg);
  if (o.smooth)
    throw ConfigError("track.smooth", "the library's Tracker is online (tracks per frame); the offline smoother "
                                      "runs in omnidist track / detect --track");
  return o;
}

}  // namespace

struct Tracker::Impl {
  Impl(Config cfg, double fps_setting, std::vector<std::string> class_names)
      : names(std::move(class_names)),
        fps(resolve_fps(cfg, fps_setting)),
        min_area(cfg.get<double>("track.min_box_area")),
        tracker(online_options(cfg), fps) {}
  std::vector<std::string> names;
  double fps, min_area;
  track::ByteTracker tracker;
  long last = -1;  ///< frame index (from the time) of the last frame tracked

  std::vector<Track> step(const std::vector<Object>& objects, long k) {
    if (k <= last) return {};  // the same time again: a repeated frame
    std::vector<eval::Detection> dets;
    dets.reserve(objects.size());
    for (const auto& o : objects) dets.push_back(api::to_detection(o));
    for (long gap = last + 1; gap < k; ++gap) tracker.update({});  // missing frames: time passes
    last = k;
    std::vector<Track> out;
    for (const auto& t : tracker.update(dets))
      if ((t.x2 - t.x1) * (t.y2 - t.y1) >= min_area) out.push_back(to_track(t, names));
    return out;
  }
};

Tracker::Tracker(const TrackerOptions& options)
    : impl_(std::make_unique<Impl>(Config::defaults(options.overrides), options.fps, std::vector<std::string>{})) {}

Tracker::Tracker(const Detector& detector, const TrackerOptions& options) {
  (void)Config::defaults(options.overrides);  // an unknown key or a bad value is an error naming it
  Config cfg = detector.impl_->loaded.cfg;
  for (const auto& o : options.overrides) cfg.apply_override(o);
  impl_ = std::make_unique<Impl>(std::move(cfg), options.fps, detector.names());
}

Tracker::~Tracker() = default;
Tracker::Tracker(Tracker&&) noexcept = default;
Tracker& Tracker::operator=(Tracker&&) noexcept = default;

std::vector<Track> Tracker::update(const std::vector<Object>& objects, double t) {
  if (!std::isfinite(t) || t < 0) throw Error("Tracker::update: the time t must be a finite number of seconds >= 0");
  return impl_->step(objects, std::lround(t * impl_->fps));
}

std::vector<Track> Tracker::update(const std::vector<Object>& objects) { return impl_->step(objects, impl_->last + 1); }

int Tracker::frame() const { return impl_->tracker.frame(); }

}  // namespace omnidist
