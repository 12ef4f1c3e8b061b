#pragma once
// The foot-point rule of the geometric baseline: an object touches the ground
// where its box comes nearest the principal point (a standing object in a
// downward fisheye points radially outwards, feet towards the centre). The
// point is the principal point clamped into the box; when the principal point
// lies inside the box the object stands under the camera (distance 0).
#include <Eigen/Core>
#include <optional>

#include "omnidist/geometry/box.hpp"
#include "omnidist/geometry/camera.hpp"

namespace omnidist::geometry {

/// Point of `box` nearest to `ref` (ref clamped into the box).
Eigen::Vector2d foot_point(const PixelBox& box, const Eigen::Vector2d& ref);

/// Foot point relative to the camera's principal point.
Eigen::Vector2d foot_point(const PixelBox& box, const Camera& cam);

/// Ground distance (m) of the foot point through `cam` (its pose and height);
/// nullopt when that pixel's ray misses the ground.
std::optional<double> foot_point_distance(const PixelBox& box, const Camera& cam);

}  // namespace omnidist::geometry
