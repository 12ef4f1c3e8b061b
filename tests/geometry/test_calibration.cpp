// calibration.yaml round trips and errors that name key and file.
#include <catch2/catch.hpp>

#include "omnidist/core/error.hpp"
#include "omnidist/geometry/calibration.hpp"
#include "test_support.hpp"

using namespace omnidist::geometry;

static Calibration base(Lens lens) {
  Calibration c;
  c.lens = std::move(lens);
  c.cx = 256.25;
  c.cy = 255.125;
  c.width = 512;
  c.height = 512;
  c.camera_height = 3.7;
  return c;
}

TEST_CASE("calibration round trip for every lens model", "[geometry][calibration]") {
  auto dir = omnidist::test::temp_dir("calib");
  std::vector<Calibration> cs = {
      base(Lens::equidistant(146.7)), base(Lens::equisolid(150.1)), base(Lens::stereographic(99.9)),
      base(Lens::orthographic(256)),
      base(Lens::kannala_brandt(140.3, {-0.0123, 0.00191, -1.5e-4, 3e-6})),
      base(Lens::table({0.1, 0.5, 1.0, 1.5, 1.75}, {0.2, 1.0, 1.9, 2.6, 2.9}, 0.0055))};
  cs[1].pose = Pose{3.7, 0.01, -0.02, 1.1};
  for (auto& c : cs) {
    INFO(to_string(c.lens.model()));
    auto path = (dir / "calibration.yaml").string();
    write_calibration(path, c);
    Calibration r = read_calibration(path);
    CHECK(r.lens.model() == c.lens.model());
    CHECK(r.cx == c.cx);
    CHECK(r.cy == c.cy);
    CHECK(r.width == 512);
    CHECK(r.height == 512);
    CHECK(r.camera_height == c.camera_height);
    CHECK(r.pose.has_value() == c.pose.has_value());
    if (c.pose) {
      CHECK(r.pose->pitch == Approx(c.pose->pitch).epsilon(1e-14));
      CHECK(r.pose->yaw == Approx(c.pose->yaw).epsilon(1e-14));
    }
    for (double t : {0.0, 0.3, 1.0, 1.6})
      if (t <= c.lens.max_theta()) CHECK(r.lens.radius(t) == Approx(c.lens.radius(t)).epsilon(1e-13));
    CHECK(r.camera().pose().height == 3.7);
    CHECK(r.camera(2.0).pose().height == 2.0);
  }
}

TEST_CASE("calibration errors name the key and the file", "[geometry][calibration]") {
  const std::string ok =
      "image_size: [512, 512]\nprincipal_point: [256, 256]\ncamera_height: 3\n"
      "lens:\n  model: equidistant\n  focal_px: 150\n";
  CHECK_NOTHROW(parse_calibration(ok, "cal.yaml"));
  auto fails_with = [](const std::string& text, const std::string& what) {
    INFO(text);
    CHECK_THROWS_WITH(parse_calibration(text, "rig/cal.yaml"),
                      Catch::Contains("rig/cal.yaml") && Catch::Contains(what));
  };
  fails_with(ok + "focal: 3\n", "key 'focal'");
  // Fuzzer finding: an image side beyond int was cast (UB) before any check.
  fails_with("image_size: [1111111111111111111111111111111111111111111111111111111111128, 64]\n"
             "principal_point: [256, 256]\ncamera_height: 3\nlens:\n  model: equidistant\n  focal_px: 150\n",
             "image_size");
  fails_with(ok + "  k: [0, 0, 0, 0]\n", "key 'lens.k'");  // not used by equidistant
  fails_with(ok + "pose: {pitch_deg: 1, tilt: 2}\n", "key 'pose.tilt'");
  fails_with("image_size: [512, 512]\nprincipal_point: [256, 256]\ncamera_height: -3\n"
             "lens: {model: equidistant, focal_px: 150}\n",
             "key 'camera_height'");
  fails_with("image_size: [512]\nprincipal_point: [256, 256]\ncamera_height: 3\n"
             "lens: {model: equidistant, focal_px: 150}\n",
             "key 'image_size'");
  fails_with("image_size: [512, 512]\nprincipal_point: [256, 256]\ncamera_height: 3\n"
             "lens: {model: fishy, focal_px: 150}\n",
             "key 'lens.model'");
  fails_with("image_size: [512, 512]\nprincipal_point: [256, abc]\ncamera_height: 3\n"
             "lens: {model: equidistant, focal_px: 150}\n",
             "key 'principal_point[1]'");
  fails_with("image_size: [512, 512]\nprincipal_point: [256, 256]\n"
             "lens: {model: equidistant, focal_px: 150}\n",
             "key 'camera_height': missing");
  fails_with("image_size: [512, 512]\nprincipal_point: [256, 256]\ncamera_height: 3\n"
             "lens: {model: table, theta_deg: [10, 5], r_mm: [1, 2], pixel_size_mm: 0.01}\n",
             "key 'lens'");
  fails_with("image_size: [512, 512]\nprincipal_point: [256, 256]\ncamera_height: 3\n"
             "lens: {model: [equidistant], focal_px: 150}\n",
             "invalid calibration");
  fails_with("image_size: [512, 512\n", "invalid YAML");
  // Unknown key reports its line.
  try {
    parse_calibration(ok + "extra: 1\n", "c.yaml");
    FAIL("no error");
  } catch (const omnidist::InputError& e) {
    CHECK(e.line() == 7);
  }
}

TEST_CASE("calibration scales with the image", "[geometry][calibration]") {
  Calibration c = base(Lens::equidistant(100));
  Calibration s = c.scaled(1024, 1024);
  CHECK(s.cx == 512.5);
  CHECK(s.lens.focal() == 200);
  CHECK_THROWS_AS(c.scaled(1024, 512), omnidist::Error);
}
