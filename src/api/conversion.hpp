#pragma once
// The public API's values from the engine's and back (one place, so the
// public types stay fixed while the engine's change).
#include <optional>
#include <string>
#include <vector>

#include "omnidist/api/objects.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/eval/detection.hpp"

namespace omnidist::api {

inline std::string class_name(int cls, const std::vector<std::string>& names) {
  return cls >= 0 && cls < static_cast<int>(names.size()) ? names[cls] : std::to_string(cls);
}

/// `level`: the nominal level of the detector's calibrated intervals.
inline Object to_object(const eval::Detection& d, const std::vector<std::string>& names, double level,
                        std::optional<float> camera_height) {
  Object o;
  o.box = {d.x1, d.y1, d.x2, d.y2};
  o.cls = d.cls;
  o.name = class_name(d.cls, names);
  o.score = d.score;
  if (d.distance >= 0) o.distance = d.distance;
  if (d.has_interval()) o.interval = DistanceInterval{d.distance_lo, d.distance_hi, level};
  if (d.distance_sigma > 0) o.distance_sigma = d.distance_sigma;
  o.camera_height = camera_height;
  return o;
}

/// An object (ours, or one a program made) as the engine's detection; Error
/// naming the field that is out of range.
inline eval::Detection to_detection(const Object& o) {
  if (!(o.box.x2 >= o.box.x1 && o.box.y2 >= o.box.y1))
    throw Error("Object.box: x2 < x1 or y2 < y1 (a corner box x1, y1, x2, y2 in pixels)");
  if (!(o.score >= 0 && o.score <= 1)) throw Error("Object.score: " + std::to_string(o.score) + " is outside [0, 1]");
  if (o.distance && !(*o.distance >= 0)) throw Error("Object.distance: " + std::to_string(*o.distance) + " is negative");
  eval::Detection d;
  d.x1 = o.box.x1, d.y1 = o.box.y1, d.x2 = o.box.x2, d.y2 = o.box.y2;
  d.score = o.score;
  d.cls = o.cls;
  d.distance = o.distance.value_or(-1.0f);
  if (o.interval) d.distance_lo = o.interval->lo, d.distance_hi = o.interval->hi;
  if (o.distance_sigma && *o.distance_sigma > 0) d.distance_sigma = *o.distance_sigma;
  return d;
}

}  // namespace omnidist::api
