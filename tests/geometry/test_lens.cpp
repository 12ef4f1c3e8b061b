// Lens models: closed forms, OpenCV's Kannala–Brandt, inverses beyond 90°.
#include <catch2/catch.hpp>

#include <cmath>
#include <opencv2/calib3d.hpp>

#include "omnidist/core/error.hpp"
#include "omnidist/geometry/camera.hpp"
#include "omnidist/geometry/lens.hpp"

using namespace omnidist::geometry;
static constexpr double kPi = 3.14159265358979323846;

static std::vector<Lens> all_lenses() {
  std::vector<double> th, r;
  for (int d = 0; d <= 100; d += 5) {
    double t = d * kPi / 180;
    th.push_back(t);
    r.push_back(1.9 * t * (1 - 0.03 * t * t));  // mm on chip
  }
  return {Lens::equidistant(150), Lens::equisolid(150), Lens::stereographic(150),
          Lens::orthographic(150), Lens::kannala_brandt(150, {-0.02, 0.003, -0.0004, 0.00002}),
          Lens::table(th, r, 0.01)};
}

TEST_CASE("lens closed forms", "[geometry][lens]") {
  const double f = 123.4;
  for (double t : {0.0, 0.1, 0.7, 1.2, 1.5707963, 1.7, 1.9}) {
    CHECK(Lens::equidistant(f).radius(t) == Approx(f * t).margin(1e-12));
    CHECK(Lens::equisolid(f).radius(t) == Approx(2 * f * std::sin(t / 2)).margin(1e-12));
    CHECK(Lens::stereographic(f).radius(t) == Approx(2 * f * std::tan(t / 2)).margin(1e-12));
    if (t <= kPi / 2) CHECK(Lens::orthographic(f).radius(t) == Approx(f * std::sin(t)).margin(1e-12));
    std::array<double, 4> k{0.01, -0.002, 0.0003, -0.00001};
    double t2 = t * t;
    double kb = f * t * (1 + k[0] * t2 + k[1] * t2 * t2 + k[2] * t2 * t2 * t2 + k[3] * t2 * t2 * t2 * t2);
    CHECK(Lens::kannala_brandt(f, k).radius(t) == Approx(kb).margin(1e-10));
  }
  CHECK(std::isnan(Lens::orthographic(f).radius(1.6)));
  CHECK(std::isnan(Lens::equidistant(f).radius(-0.1)));
  CHECK(std::isnan(Lens::equidistant(f).theta(f * 4)));
  CHECK(Lens::equisolid(f).max_radius() == Approx(2 * f));
}

TEST_CASE("every lens inverts exactly, also beyond 90 degrees", "[geometry][lens]") {
  for (const Lens& l : all_lenses()) {
    INFO(to_string(l.model()));
    CHECK(l.radius(0) == Approx(0).margin(1e-12));
    double prev = -1;
    for (int i = 0; i <= 400; ++i) {
      double t = l.max_theta() * i / 400;
      double r = l.radius(t);
      REQUIRE(std::isfinite(r));
      CHECK(r > prev);  // strictly increasing
      prev = r;
      CHECK(l.theta(r) == Approx(t).margin(1e-12));
    }
    if (l.model() != LensModel::Orthographic) CHECK(l.max_theta() > 100 * kPi / 180 - 1e-9);
  }
}

TEST_CASE("Kannala-Brandt matches cv::fisheye::projectPoints below 90 degrees", "[geometry][lens]") {
  const double f = 310.0, cx = 640.3, cy = 479.7;
  std::array<double, 4> k{-0.013, 0.0021, -0.0007, 0.00005};
  Camera cam(Lens::kannala_brandt(f, k), cx, cy, 1280, 960);
  std::vector<cv::Point3d> obj;
  for (int a = 0; a < 12; ++a)
    for (int d = 1; d < 89; d += 4) {
      double t = d * kPi / 180, phi = a * kPi / 6 + 0.1;
      obj.emplace_back(std::sin(t) * std::cos(phi), std::sin(t) * std::sin(phi), std::cos(t));
    }
  cv::Matx33d K(f, 0, cx, 0, f, cy, 0, 0, 1);
  cv::Vec4d D(k[0], k[1], k[2], k[3]);
  std::vector<cv::Point2d> img;
  cv::fisheye::projectPoints(obj, img, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D);
  for (size_t i = 0; i < obj.size(); ++i) {
    auto p = cam.ray_camera_to_pixel({obj[i].x, obj[i].y, obj[i].z});
    REQUIRE(p);
    CHECK(p->x() == Approx(img[i].x).margin(1e-6));
    CHECK(p->y() == Approx(img[i].y).margin(1e-6));
  }
}

TEST_CASE("pixel -> ray -> pixel within 1e-6 px for every lens", "[geometry][lens]") {
  for (const Lens& l : all_lenses()) {
    INFO(to_string(l.model()));
    const double R = l.max_radius();
    Camera cam(l, R + 3.25, R - 1.5, int(2 * R + 8), int(2 * R + 8),
               Pose{2.0, 0.05, -0.03, 0.4});
    double worst = 0;
    bool beyond_90 = false;
    for (int i = 0; i <= 60; ++i)
      for (int j = 0; j <= 60; ++j) {
        Eigen::Vector2d px(cam.cx() - R + 2 * R * i / 60.0, cam.cy() - R + 2 * R * j / 60.0);
        auto ray = cam.pixel_to_ray(px);
        double rr = std::hypot(px.x() - cam.cx(), px.y() - cam.cy());
        if (rr > R * (1 + 1e-9)) {
          CHECK(!ray);
          continue;
        }
        // At θ = π every azimuth is the same ray: the inverse is ill-posed there.
        if (rr > 0.995 * R) continue;
        REQUIRE(ray);
        CHECK(ray->norm() == Approx(1.0).margin(1e-12));
        auto cray = cam.pixel_to_ray_camera(px);
        if (cray->z() < 0) beyond_90 = true;
        auto back = cam.ray_to_pixel(*ray);
        REQUIRE(back);
        worst = std::max(worst, (*back - px).norm());
      }
    CHECK(worst < 1e-6);
    if (l.model() != LensModel::Orthographic) CHECK(beyond_90);
  }
}

TEST_CASE("lens table interpolates monotonically and exactly at its nodes", "[geometry][lens]") {
  // Table sampled every 10 degrees from an equisolid lens with f = 1.5 mm.
  std::vector<double> th, r;
  for (int d = 10; d <= 110; d += 10) {
    th.push_back(d * kPi / 180);
    r.push_back(3.0 * std::sin(th.back() / 2));
  }
  Lens l = Lens::table(th, r, 0.01);  // 0.01 mm/px -> f = 150 px
  CHECK(l.table_theta().size() == th.size() + 1);  // (0, 0) was added
  for (size_t i = 0; i < th.size(); ++i) CHECK(l.radius(th[i]) == Approx(r[i] / 0.01).epsilon(1e-14));
  Lens truth = Lens::equisolid(150);
  for (int i = 0; i <= 1000; ++i) {
    double t = l.max_theta() * i / 1000;
    CHECK(std::abs(l.radius(t) - truth.radius(t)) < 0.05);
  }
  CHECK(l.focal() == Approx(150).epsilon(0.01));
  CHECK_THROWS_AS(Lens::table({0.1, 0.2, 0.15}, {1, 2, 3}, 0.01), omnidist::Error);
  CHECK_THROWS_AS(Lens::table({0.1, 0.2}, {1, 0.5}, 0.01), omnidist::Error);
  CHECK_THROWS_AS(Lens::table({0.1, 0.2}, {1, 2}, 0), omnidist::Error);
}

TEST_CASE("Kannala-Brandt validity ends where the polynomial turns", "[geometry][lens]") {
  Lens l = Lens::kannala_brandt(100, {-0.2, 0, 0, 0});  // dr/dθ = f(1 - 0.6θ²) -> θ* = 1.291
  CHECK(l.max_theta() == Approx(std::sqrt(1 / 0.6)).epsilon(1e-6));
  CHECK(std::isnan(l.radius(1.4)));
  CHECK(l.theta(l.radius(1.2)) == Approx(1.2).margin(1e-12));
  CHECK(lens_model_from_string("kannala_brandt") == LensModel::KannalaBrandt);
  CHECK_THROWS_WITH(lens_model_from_string("fisheye"), Catch::Contains("unknown lens model"));
}

TEST_CASE("scaled lens scales radii", "[geometry][lens]") {
  for (const Lens& l : all_lenses()) {
    Lens s = l.scaled(2.0);
    CHECK(s.model() == l.model());
    CHECK(s.radius(1.0) == Approx(2 * l.radius(1.0)).epsilon(1e-12));
  }
}
