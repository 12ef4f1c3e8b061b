#pragma once
// What a detector finds in an image: objects with a box, a class, a score and
// a distance in metres. Plain values of the stable API (omnidist/omnidist.hpp),
// independent of the types the engine uses inside.
#include <optional>
#include <string>

namespace omnidist {

/// A corner box in the image's own pixels (continuous coordinates: the image
/// spans [0, width] x [0, height]).
struct Box {
  float x1 = 0, y1 = 0, x2 = 0, y2 = 0;
  float width() const { return x2 - x1; }
  float height() const { return y2 - y1; }
};

/// A calibrated distance interval [lo, hi] in metres that holds the true
/// distance with probability `level` (docs/metrics.md, distance intervals).
struct DistanceInterval {
  float lo = 0, hi = 0;
  double level = 0;
};

/// One detected object.
struct Object {
  Box box;
  int cls = 0;           ///< class index
  std::string name;      ///< class name (the checkpoint's or the dataset's)
  float score = 0;       ///< confidence in [0, 1]
  /// Ground distance from the point below the camera to the object (m);
  /// empty when the model has no distance output.
  std::optional<float> distance;
  /// The calibrated interval around `distance`, for a checkpoint with a
  /// distance-scale head and a calibration (`omnidist calibrate`).
  std::optional<DistanceInterval> interval;
  /// One standard deviation of `distance` (m), half the calibrated 68.27 %
  /// interval; the tracker weighs the distance by it. Empty without a calibration.
  std::optional<float> distance_sigma;
  /// The image's camera height (m) for a model with the camera-height head
  /// (model.camera_height); the same for every object of an image.
  std::optional<float> camera_height;
};

}  // namespace omnidist
