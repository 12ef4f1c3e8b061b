#pragma once
// Multi-object tracking with distance, frame by frame: a ByteTrack-style
// tracker whose tracks carry a filtered range and range rate. The same
// tracker and settings as `omnidist track` with its range filter
// (track.filter=range; docs/tracking.md, docs/api.md).
//
//   omnidist::DetectorOptions d;
//   d.conf = 0.1;  // the tracker's second stage needs the low-score objects
//   omnidist::Detector det("best.ckpt", d);
//   omnidist::Tracker tracker(det, {/*fps=*/10});  // 10 frames per second
//   for (int k = 0; cap.read(frame); ++k)
//     for (const omnidist::Track& t : tracker.update(det.detect(frame), k / 10.0)) ...
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "omnidist/api/objects.hpp"

namespace omnidist {

class Detector;

struct TrackerOptions {
  /// Frames per second of the source: turns times into frame steps (a gap
  /// of several frames lets the tracks coast) and scales the lost-track
  /// buffer. 0: track.fps, else 10 (as `omnidist track` on a folder of frames).
  double fps = 0;
  /// The track.* settings as `key=value` (e.g. "track.high_thresh=0.6";
  /// configs/default.yaml lists them); unset keys keep the detector's
  /// config's values, or the defaults.
  std::vector<std::string> overrides;
};

/// One track in one frame.
struct Track {
  int id = 0;         ///< 1, 2, … in order of birth
  int cls = 0;        ///< the class of its latest object
  std::string name;   ///< class name (when the tracker knows the names)
  Box box;            ///< the filtered box (image pixels)
  float score = 0;    ///< of the latest matched object
  /// The filtered range (m); empty when the objects carry no distance.
  std::optional<float> distance;
  float range_rate = 0;   ///< m/s; negative: approaching
  float range_sigma = 0;  ///< standard deviation of the filtered range (m)
  /// This frame's measured distance (the detector's); empty without one.
  std::optional<float> measured_distance;
  int age = 0;        ///< frames since birth
};

class Tracker {
 public:
  /// With the default track.* settings and the overrides.
  explicit Tracker(const TrackerOptions& options = {});
  /// With the detector's config (its checkpoint's track.* keys) and class names.
  Tracker(const Detector& detector, const TrackerOptions& options = {});
  ~Tracker();
  Tracker(Tracker&&) noexcept;
  Tracker& operator=(Tracker&&) noexcept;
  Tracker(const Tracker&) = delete;
  Tracker& operator=(const Tracker&) = delete;

  /// One frame's objects at time `t` (s) → the confirmed tracks matched in
  /// it (tracks smaller than track.min_box_area left out). Frames missing
  /// between two times pass as empty frames; a time that does not advance a
  /// frame (at `fps`) is a repeated frame, skipped: no tracks.
  std::vector<Track> update(const std::vector<Object>& objects, double t);
  /// The next frame (one frame after the previous one).
  std::vector<Track> update(const std::vector<Object>& objects);
  /// Frames tracked so far (the skipped ones not counted; gaps counted).
  int frame() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace omnidist
