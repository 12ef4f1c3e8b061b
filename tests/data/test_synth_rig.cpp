// Rig-range options of the synthetic generator (the generalization study):
// they replace only the rig draws, leave the scene's other draws alone, and
// set the calibration the dataset describes.
#include <catch2/catch.hpp>

#include <cmath>

#include "omnidist/data/synth.hpp"

using namespace omnidist;

TEST_CASE("synth rig ranges replace only the rig", "[synth]") {
  data::SynthOptions base;
  base.preset = "loaf";
  base.imgsz = 128;
  data::SynthOptions o = base;
  o.height_range = {6.0, 7.0};
  o.tilt_deg = 0.0;
  o.pp_shift_px = 0.0;
  o.lens = "stereographic";
  const auto p0 = data::synth_preset(base);
  const auto p = data::synth_preset(o);
  CHECK(p.nominal.camera_height == Approx(6.5));
  CHECK(p.nominal.lens.model() == geometry::LensModel::Stereographic);
  // Same image circle at the preset's half field of view.
  CHECK(p.nominal.lens.radius(0.5 * p.fov_deg * 3.14159265358979323846 / 180) == Approx(0.49 * 128));
  CHECK(p0.nominal.camera_height == Approx(5.0));
  for (int i = 0; i < 20; ++i) {
    const auto s0 = data::sample_synth_scene(p0, base, i);
    const auto s = data::sample_synth_scene(p, o, i);
    const auto& pose = s.camera.pose();
    CHECK(pose.height >= 6.0);
    CHECK(pose.height <= 7.0);
    CHECK(pose.pitch == 0.0);
    CHECK(pose.roll == 0.0);
    CHECK(s.camera.cx() == 64.0);
    CHECK(s.camera.cy() == 64.0);
    REQUIRE(s.objects.size() == s0.objects.size());
    for (size_t k = 0; k < s.objects.size(); ++k) CHECK(s.objects[k].distance == s0.objects[k].distance);
  }
  o.lens = "fisheye";
  CHECK_THROWS_WITH(data::synth_preset(o), Catch::Contains("unknown --lens"));
}
