// Camera pose, ground distances (level and tilted) and the foot-point rule.
#include <catch2/catch.hpp>

#include <cmath>

#include "omnidist/geometry/camera.hpp"
#include "omnidist/geometry/foot_point.hpp"

using namespace omnidist::geometry;
static constexpr double kPi = 3.14159265358979323846;
static constexpr double kDeg = kPi / 180;

TEST_CASE("level camera: ground distance is h tan(theta)", "[geometry][camera]") {
  const double f = 100, h = 3.0;
  Camera cam(Lens::equidistant(f), 256, 256, 512, 512, Pose{h});
  for (double deg : {0.0, 10.0, 30.0, 45.0, 60.0, 80.0, 89.0}) {
    double t = deg * kDeg;
    for (double phi : {0.0, 0.7, 2.0, 4.0}) {
      Eigen::Vector2d px(256 + f * t * std::cos(phi), 256 + f * t * std::sin(phi));
      auto d = cam.ground_distance(px);
      REQUIRE(d);
      CHECK(*d == Approx(h * std::tan(t)).epsilon(1e-12).margin(1e-12));
      auto g = cam.pixel_to_ground(px);
      CHECK(g->z() == Approx(h));
      if (deg > 0) CHECK(std::atan2(g->y(), g->x()) == Approx(std::remainder(phi, 2 * kPi)).margin(1e-9));
    }
  }
  CHECK(*cam.ground_distance({256 + f * 45 * kDeg, 256}) == Approx(3.0));  // 45° -> d = h
  CHECK_FALSE(cam.ground_distance({256 + f * 90 * kDeg, 256}));   // horizon
  CHECK_FALSE(cam.ground_distance({256 + f * 100 * kDeg, 256}));  // sky (θ > 90°)
  CHECK(*level_ground_distance(2.0, 60 * kDeg) == Approx(2 * std::sqrt(3.0)));
  CHECK_FALSE(level_ground_distance(2.0, 95 * kDeg));
}

TEST_CASE("tilted camera: hand-computed ray-plane intersections", "[geometry][camera]") {
  const double f = 100, h = 4.0;
  Lens lens = Lens::equidistant(f);
  SECTION("pitch: optical axis hits the ground at h tan(pitch), towards -y") {
    Camera cam(lens, 256, 256, 512, 512, Pose{h, 30 * kDeg, 0, 0});
    auto g = cam.pixel_to_ground({256, 256});
    REQUIRE(g);
    CHECK(g->x() == Approx(0).margin(1e-12));
    CHECK(g->y() == Approx(-h * std::tan(30 * kDeg)));
    // The nadir pixel sits 30° towards +y in the image: distance 0.
    auto n = cam.nadir_pixel();
    CHECK(n->x() == Approx(256));
    CHECK(n->y() == Approx(256 + f * 30 * kDeg));
    CHECK(*cam.ground_distance(*n) == Approx(0).margin(1e-9));
  }
  SECTION("pitch 15°: a ray at 80° towards +y leaves at 65° from the vertical") {
    Camera cam(lens, 256, 256, 512, 512, Pose{h, 15 * kDeg, 0, 0});
    auto d = cam.ground_distance({256, 256 + f * 80 * kDeg});
    REQUIRE(d);
    CHECK(*d == Approx(h * std::tan(65 * kDeg)));
    // ... and the opposite ray at 80° towards -y is at 95°: sky.
    CHECK_FALSE(cam.ground_distance({256, 256 - f * 80 * kDeg}));
  }
  SECTION("roll: optical axis tips towards +x") {
    Camera cam(lens, 256, 256, 512, 512, Pose{h, 0, 20 * kDeg, 0});
    auto g = cam.pixel_to_ground({256, 256});
    CHECK(g->x() == Approx(h * std::tan(20 * kDeg)));
    CHECK(g->y() == Approx(0).margin(1e-12));
  }
  SECTION("general: explicit matrices Rz·Ry·Rx") {
    double p = 7 * kDeg, r = -4 * kDeg, y = 33 * kDeg;
    Camera cam(lens, 250.5, 260.25, 512, 512, Pose{h, p, r, y});
    Eigen::Matrix3d Rx, Ry, Rz;
    Rx << 1, 0, 0, 0, std::cos(p), -std::sin(p), 0, std::sin(p), std::cos(p);
    Ry << std::cos(r), 0, std::sin(r), 0, 1, 0, -std::sin(r), 0, std::cos(r);
    Rz << std::cos(y), -std::sin(y), 0, std::sin(y), std::cos(y), 0, 0, 0, 1;
    Eigen::Vector2d px(330, 180);
    double t = std::hypot(330 - 250.5, 180 - 260.25) / f, phi = std::atan2(180 - 260.25, 330 - 250.5);
    Eigen::Vector3d ray_c(std::sin(t) * std::cos(phi), std::sin(t) * std::sin(phi), std::cos(t));
    Eigen::Vector3d ray_w = Rz * Ry * Rx * ray_c;
    Eigen::Vector3d hit = ray_w * (h / ray_w.z());
    CHECK((*cam.pixel_to_ray(px) - ray_w).norm() < 1e-12);
    CHECK(*cam.ground_distance(px) == Approx(std::hypot(hit.x(), hit.y())).epsilon(1e-12));
    // Yaw turns the ground point but keeps its distance.
    Camera no_yaw(lens, 250.5, 260.25, 512, 512, Pose{h, p, r, 0});
    CHECK(*no_yaw.ground_distance(px) == Approx(*cam.ground_distance(px)).epsilon(1e-12));
    // world point -> pixel -> same world point
    auto back = cam.world_to_pixel(hit);
    CHECK((*back - px).norm() < 1e-9);
  }
}

TEST_CASE("foot point: nearest box point to the principal point", "[geometry][foot_point]") {
  const double f = 100, h = 5.0;
  Camera cam(Lens::equidistant(f), 256, 256, 512, 512, Pose{h});
  // Box to the right of the centre: foot point on its left edge at the centre row.
  PixelBox right{300, 200, 340, 320};
  auto fp = foot_point(right, cam);
  CHECK(fp.x() == 300);
  CHECK(fp.y() == 256);
  CHECK(*foot_point_distance(right, cam) == Approx(h * std::tan(44.0 / f)));
  // Box up-left: the corner nearest to the centre.
  PixelBox ul{100, 120, 180, 200};
  fp = foot_point(ul, cam);
  CHECK(fp.x() == 180);
  CHECK(fp.y() == 200);
  CHECK(*foot_point_distance(ul, cam) == Approx(h * std::tan(std::hypot(76, 56) / f)));
  // Box over the principal point: the object stands under the camera.
  CHECK(*foot_point_distance(PixelBox{240, 250, 300, 300}, cam) == Approx(0).margin(1e-12));
  // Reversed corners are accepted.
  CHECK(foot_point(PixelBox{340, 320, 300, 200}, cam) == foot_point(right, cam));
}
