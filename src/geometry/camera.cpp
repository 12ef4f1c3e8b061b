#include "omnidist/geometry/camera.hpp"

#include <Eigen/Geometry>
#include <cmath>

#include "omnidist/core/error.hpp"

namespace omnidist::geometry {

Eigen::Matrix3d Pose::rotation() const {
  using Eigen::AngleAxisd;
  using Eigen::Vector3d;
  return (AngleAxisd(yaw, Vector3d::UnitZ()) * AngleAxisd(roll, Vector3d::UnitY()) *
          AngleAxisd(pitch, Vector3d::UnitX()))
      .toRotationMatrix();
}

Camera::Camera(Lens lens, double cx, double cy, int width, int height, Pose pose)
    : lens_(std::move(lens)), cx_(cx), cy_(cy), w_(width), h_(height), pose_(pose) {
  OD_CHECK(width > 0 && height > 0, "camera image size must be positive, got ", width, "x",
           height);
  OD_CHECK(std::isfinite(cx) && std::isfinite(cy), "camera principal point is not finite");
  OD_CHECK(std::isfinite(pose.height) && pose.height > 0, "camera height must be positive, got ",
           pose.height);
  R_ = pose_.rotation();
}

bool Camera::in_image(const Eigen::Vector2d& px) const {
  return px.x() >= 0 && px.y() >= 0 && px.x() <= w_ && px.y() <= h_;
}

std::optional<Eigen::Vector3d> Camera::pixel_to_ray_camera(const Eigen::Vector2d& px) const {
  double dx = px.x() - cx_, dy = px.y() - cy_;
  double r = std::hypot(dx, dy);
  double t = lens_.theta(r);
  if (!std::isfinite(t)) return std::nullopt;
  if (r == 0) return Eigen::Vector3d(0, 0, 1);
  double s = std::sin(t) / r;
  return Eigen::Vector3d(dx * s, dy * s, std::cos(t));
}

std::optional<Eigen::Vector2d> Camera::ray_camera_to_pixel(const Eigen::Vector3d& ray) const {
  double rho = std::hypot(ray.x(), ray.y());
  if (rho == 0 && ray.z() == 0) return std::nullopt;
  double t = std::atan2(rho, ray.z());
  double r = lens_.radius(t);
  if (!std::isfinite(r)) return std::nullopt;
  if (rho == 0) return Eigen::Vector2d(cx_, cy_);
  return Eigen::Vector2d(cx_ + r * ray.x() / rho, cy_ + r * ray.y() / rho);
}

std::optional<Eigen::Vector3d> Camera::pixel_to_ray(const Eigen::Vector2d& px) const {
  auto c = pixel_to_ray_camera(px);
  if (!c) return std::nullopt;
  return Eigen::Vector3d(R_ * *c);
}

std::optional<Eigen::Vector2d> Camera::ray_to_pixel(const Eigen::Vector3d& ray_world) const {
  return ray_camera_to_pixel(R_.transpose() * ray_world);
}

std::optional<Eigen::Vector2d> Camera::world_to_pixel(const Eigen::Vector3d& p) const {
  return ray_to_pixel(p);
}

std::optional<Eigen::Vector3d> Camera::pixel_to_ground(const Eigen::Vector2d& px) const {
  auto d = pixel_to_ray(px);
  // A ray grazing the horizon meets the ground absurdly far away; treat it as a miss.
  if (!d || !(d->z() > 1e-12)) return std::nullopt;
  return Eigen::Vector3d(*d * (pose_.height / d->z()));
}

std::optional<double> Camera::ground_distance(const Eigen::Vector2d& px) const {
  auto g = pixel_to_ground(px);
  if (!g) return std::nullopt;
  return std::hypot(g->x(), g->y());
}

std::optional<Eigen::Vector2d> Camera::nadir_pixel() const {
  return ray_to_pixel(Eigen::Vector3d(0, 0, 1));
}

Camera Camera::with_pose(const Pose& p) const { return Camera(lens_, cx_, cy_, w_, h_, p); }

Camera Camera::with_height(double h) const {
  Pose p = pose_;
  p.height = h;
  return with_pose(p);
}

std::optional<double> level_ground_distance(double height, double theta) {
  if (!(theta >= 0 && theta < 0.5 * 3.14159265358979323846)) return std::nullopt;
  return height * std::tan(theta);
}

}  // namespace omnidist::geometry
