#pragma once
// A downward-facing fisheye camera: lens + principal point + image size
// (intrinsics) and height + pitch/roll/yaw (pose).
//
// Frames (docs/geometry.md):
//  - camera: x along image columns (right), y along image rows (down), z the
//    optical axis; a ray at angle θ from z and image azimuth φ is
//    (sinθ cosφ, sinθ sinφ, cosθ), φ = atan2(v - cy, u - cx).
//  - world: origin at the camera centre, z straight down (gravity); the ground
//    is the plane z = height. world = R · camera, R = Rz(yaw)·Ry(roll)·Rx(pitch).
//    A level camera (all angles 0) has world == camera.
// Pixel coordinates are continuous, the image spans [0, W] x [0, H].
//
//   Camera cam(Lens::equidistant(160), 256, 256, 512, 512, Pose{3.0});
//   auto d = cam.ground_distance({400, 256});   // h·tanθ for a level camera
#include <Eigen/Core>
#include <optional>

#include "omnidist/geometry/lens.hpp"

namespace omnidist::geometry {

/// Mounting pose; angles in radians.
struct Pose {
  double height = 1.0;  ///< camera centre above the ground plane (m)
  double pitch = 0.0;   ///< about the world x axis
  double roll = 0.0;    ///< about the world y axis
  double yaw = 0.0;     ///< about the vertical (does not change ground distances)
  /// world_from_camera rotation Rz(yaw)·Ry(roll)·Rx(pitch).
  Eigen::Matrix3d rotation() const;
  bool level() const { return pitch == 0.0 && roll == 0.0; }
};

class Camera {
 public:
  Camera() = default;
  Camera(Lens lens, double cx, double cy, int width, int height, Pose pose = {});

  const Lens& lens() const { return lens_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  int width() const { return w_; }
  int height() const { return h_; }
  const Pose& pose() const { return pose_; }
  const Eigen::Matrix3d& rotation() const { return R_; }
  bool in_image(const Eigen::Vector2d& px) const;

  /// Unit ray in the camera frame; nullopt beyond the lens' image circle.
  std::optional<Eigen::Vector3d> pixel_to_ray_camera(const Eigen::Vector2d& px) const;
  /// Pixel of a camera-frame direction (any length); nullopt when θ > max_theta.
  std::optional<Eigen::Vector2d> ray_camera_to_pixel(const Eigen::Vector3d& ray) const;
  /// Unit ray in the world frame (z down).
  std::optional<Eigen::Vector3d> pixel_to_ray(const Eigen::Vector2d& px) const;
  std::optional<Eigen::Vector2d> ray_to_pixel(const Eigen::Vector3d& ray_world) const;
  /// Pixel of a world point given relative to the camera centre.
  std::optional<Eigen::Vector2d> world_to_pixel(const Eigen::Vector3d& p) const;
  /// Ground hit of the pixel's ray, world frame (z == height); nullopt when the
  /// ray is horizontal or points up (never reaches the ground).
  std::optional<Eigen::Vector3d> pixel_to_ground(const Eigen::Vector2d& px) const;
  /// Ground distance from the nadir point (0, 0, height) to the hit point.
  std::optional<double> ground_distance(const Eigen::Vector2d& px) const;
  /// Pixel of the nadir direction (the principal point for a level camera).
  std::optional<Eigen::Vector2d> nadir_pixel() const;

  /// Same camera with another pose / another height.
  Camera with_pose(const Pose& p) const;
  Camera with_height(double h) const;

 private:
  Lens lens_;
  double cx_ = 0, cy_ = 0;
  int w_ = 0, h_ = 0;
  Pose pose_;
  Eigen::Matrix3d R_ = Eigen::Matrix3d::Identity();
};

/// Ground distance of a ray at angle θ from the nadir for a level camera at
/// height h: h·tanθ, nullopt for θ ≥ π/2.
std::optional<double> level_ground_distance(double height, double theta);

}  // namespace omnidist::geometry
