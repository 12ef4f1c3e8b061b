// The geometric baseline (Y7-Geo) on synthetic scenes: exact on the nominal
// rig, degraded when each image's rig varies around it (the paper's point).
#include <catch2/catch.hpp>

#include <cmath>

#include "omnidist/data/synth.hpp"
#include "omnidist/eval/distance_estimator.hpp"

using namespace omnidist;

namespace {

struct GeoScore {
  double mean_rel = 0, mean_abs = 0;
  int n = 0;
};

// Geometric estimates on the ground-truth boxes of `images` rendered scenes.
GeoScore score_geometric(const std::string& preset, double perturb, int images) {
  const int imgsz = 128;
  auto p = data::synth_preset(preset, imgsz);
  data::SynthOptions o;
  o.preset = preset;
  o.imgsz = imgsz;
  o.perturb = perturb;
  o.seed = 7;
  eval::GeometricDistance geo(p.nominal, p.d_max);
  GeoScore s;
  for (int i = 0; i < images; ++i) {
    auto scene = data::sample_synth_scene(p, o, i);
    auto r = data::render_synth_scene(scene, 1, false, 4);
    std::vector<eval::Detection> dets;
    std::vector<double> truth;
    for (const auto& ob : r.objects) {
      dets.push_back({float(ob.box.x1), float(ob.box.y1), float(ob.box.x2), float(ob.box.y2), 1.0f, ob.cls});
      truth.push_back(ob.distance);
    }
    geo.estimate(cv::Mat(), {imgsz, imgsz}, dets);
    for (size_t k = 0; k < dets.size(); ++k) {
      if (truth[k] < 1.0) continue;  // under the camera the relative error is meaningless
      const double e = std::fabs(dets[k].distance - truth[k]);
      s.mean_abs += e;
      s.mean_rel += e / truth[k];
      ++s.n;
    }
  }
  if (s.n) s.mean_abs /= s.n, s.mean_rel /= s.n;
  return s;
}

}  // namespace

TEST_CASE("Geometric distance reproduces the nominal rig and degrades when it is perturbed") {
  const auto exact = score_geometric("loaf", 0.0, 4);
  const auto perturbed = score_geometric("loaf", 1.0, 4);
  INFO("nominal: n " << exact.n << " rel " << exact.mean_rel << " abs " << exact.mean_abs);
  INFO("perturbed: n " << perturbed.n << " rel " << perturbed.mean_rel << " abs " << perturbed.mean_abs);
  REQUIRE(exact.n >= 8);
  REQUIRE(perturbed.n >= 8);
  // Left: pixel-quantised boxes of a 128 px image only.
  CHECK(exact.mean_rel < 0.08);
  // Camera heights 2–8 m against a nominal 5 m: tens of percent.
  CHECK(perturbed.mean_rel > 2 * exact.mean_rel);
  CHECK(perturbed.mean_rel > 0.1);
}

TEST_CASE("Geometric distance: foot point under the camera is 0, beyond the horizon d_max") {
  auto p = data::synth_preset("loaf", 128);
  eval::GeometricDistance geo(p.nominal, p.d_max);
  const float cx = float(p.nominal.cx), cy = float(p.nominal.cy);
  std::vector<eval::Detection> d{{cx - 5, cy - 5, cx + 5, cy + 5, 1, 0}, {0, 0, 2, 2, 1, 0}};
  geo.estimate(cv::Mat(), {128, 128}, d);
  CHECK(d[0].distance == Approx(0).margin(1e-6));
  CHECK(d[1].distance == Approx(p.d_max));  // the corner of the image lies beyond the lens/horizon
  // Rescaled calibration: the same box in a 256 px image gives the same distance.
  std::vector<eval::Detection> a{{cx + 20, cy, cx + 30, cy + 10, 1, 0}};
  std::vector<eval::Detection> b{{2 * (cx + 20), 2 * cy, 2 * (cx + 30), 2 * (cy + 10), 1, 0}};
  geo.estimate(cv::Mat(), {128, 128}, a);
  geo.estimate(cv::Mat(), {256, 256}, b);
  CHECK(a[0].distance == Approx(b[0].distance).epsilon(1e-6));
  CHECK(a[0].distance > 0);
}
