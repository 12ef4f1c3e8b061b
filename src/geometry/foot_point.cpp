#include "omnidist/geometry/foot_point.hpp"

#include <algorithm>

namespace omnidist::geometry {

Eigen::Vector2d foot_point(const PixelBox& b, const Eigen::Vector2d& ref) {
  double x1 = std::min(b.x1, b.x2), x2 = std::max(b.x1, b.x2);
  double y1 = std::min(b.y1, b.y2), y2 = std::max(b.y1, b.y2);
  return {std::clamp(ref.x(), x1, x2), std::clamp(ref.y(), y1, y2)};
}

Eigen::Vector2d foot_point(const PixelBox& b, const Camera& cam) {
  return foot_point(b, Eigen::Vector2d(cam.cx(), cam.cy()));
}

std::optional<double> foot_point_distance(const PixelBox& b, const Camera& cam) {
  return cam.ground_distance(foot_point(b, cam));
}

}  // namespace omnidist::geometry
