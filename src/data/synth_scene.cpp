// Synthetic presets and scene sampling (what is where); rendering is in
// synth_render.cpp, dataset writing in synth_dataset.cpp.
#include <algorithm>

#include <fmt/format.h>
#include <cmath>

#include "omnidist/core/error.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/data/synth.hpp"
#include "synth_internal.hpp"

namespace omnidist::data {
namespace {
using geometry::Calibration;
using geometry::Lens;
using synth_detail::Placer;
using synth_detail::Rng;
using synth_detail::bound_radius;
using synth_detail::boat;
using synth_detail::buoy;
using synth_detail::car;
using synth_detail::person;
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180;

// Fraction of the half image the image circle fills (a thin black ring stays).
constexpr double kCircleFill = 0.49;

// The "measured" table of the loaf lens: r(θ) = f·(θ − 0.04θ³ + 0.004θ⁵) mm,
// listed every 5° like a data sheet.
double loaf_r_mm(double t) { return 1.6 * (t - 0.04 * t * t * t + 0.004 * std::pow(t, 5)); }

cv::Vec3f jitter(Rng& g, cv::Vec3f c, double a) {
  for (int i = 0; i < 3; ++i) c[i] = float(std::clamp(c[i] * (1 + g.uniform(-a, a)), 0.0, 1.0));
  return c;
}

cv::Vec3f pick(Rng& g, std::initializer_list<cv::Vec3f> cs) {
  auto it = cs.begin();
  std::advance(it, g.index(int(cs.size())));
  return *it;
}

SynthPart cylinder(Eigen::Vector2d c, double r, double z0, double z1, cv::Vec3f rgb, bool grounded) {
  SynthPart p;
  p.shape = SynthShape::Cylinder;
  p.centre = c;
  p.radius = r;
  p.z0 = z0;
  p.z1 = z1;
  p.rgb = rgb;
  p.grounded = grounded;
  return p;
}

SynthPart sphere(Eigen::Vector2d c, double r, double zc, cv::Vec3f rgb) {
  SynthPart p;
  p.shape = SynthShape::Sphere;
  p.centre = c;
  p.radius = r;
  p.z0 = p.z1 = zc;
  p.rgb = rgb;
  return p;
}

SynthPart box(Eigen::Vector2d c, double hl, double hw, double yaw, double z0, double z1,
              cv::Vec3f rgb, bool grounded) {
  SynthPart p;
  p.shape = SynthShape::Box;
  p.centre = c;
  p.half_length = hl;
  p.half_width = hw;
  p.yaw = yaw;
  p.z0 = z0;
  p.z1 = z1;
  p.rgb = rgb;
  p.grounded = grounded;
  return p;
}

}  // namespace

namespace synth_detail {

// People: legs (the footprint), torso, head; 1.5–1.9 m tall, 0.5 m wide.
std::vector<SynthPart> person(Rng& g, Eigen::Vector2d c) {
  double H = g.uniform(1.5, 1.9);
  cv::Vec3f legs = jitter(g, pick(g, {{0.10f, 0.12f, 0.25f}, {0.08f, 0.08f, 0.08f},
                                      {0.45f, 0.40f, 0.30f}, {0.25f, 0.27f, 0.30f}}), 0.2);
  cv::Vec3f shirt = jitter(g, pick(g, {{0.80f, 0.15f, 0.12f}, {0.15f, 0.35f, 0.75f},
                                       {0.92f, 0.92f, 0.90f}, {0.95f, 0.75f, 0.15f},
                                       {0.20f, 0.55f, 0.30f}, {0.30f, 0.30f, 0.32f}}), 0.2);
  cv::Vec3f skin = jitter(g, pick(g, {{0.85f, 0.65f, 0.52f}, {0.55f, 0.38f, 0.28f},
                                      {0.30f, 0.20f, 0.15f}}), 0.1);
  double r_head = 0.115;
  return {cylinder(c, 0.19, 0.0, 0.47 * H, legs, true),
          cylinder(c, 0.25, 0.47 * H, H - 2.05 * r_head, shirt, false),
          sphere(c, r_head, H - r_head, skin)};
}

// Cars: 4.5 x 1.8 x 1.5 m; dark band (tyres, sills) under the body, cabin on top.
std::vector<SynthPart> car(Rng& g, Eigen::Vector2d c, double yaw) {
  double hl = 0.5 * g.uniform(4.2, 4.8), hw = 0.5 * g.uniform(1.7, 1.9);
  double H = g.uniform(1.4, 1.6);
  cv::Vec3f paint = jitter(g, pick(g, {{0.85f, 0.85f, 0.85f}, {0.10f, 0.10f, 0.12f},
                                       {0.60f, 0.08f, 0.08f}, {0.10f, 0.20f, 0.55f},
                                       {0.55f, 0.56f, 0.58f}}), 0.1);
  Eigen::Vector2d fwd(std::cos(yaw), std::sin(yaw));
  return {box(c, hl, hw, yaw, 0.0, 0.3, {0.06f, 0.06f, 0.06f}, true),
          box(c, hl, hw, yaw, 0.3, 0.55 * H, paint, false),
          box(c - 0.1 * hl * fwd, 0.55 * hl, 0.92 * hw, yaw, 0.55 * H, H, paint * 0.35f +
              cv::Vec3f(0.12f, 0.14f, 0.18f), false)};
}

// Boats: 6–15 m hulls at the waterline with a cabin.
std::vector<SynthPart> boat(Rng& g, Eigen::Vector2d c, double yaw) {
  double L = g.uniform(6, 15), W = L * g.uniform(0.30, 0.38), hull = g.uniform(0.8, 1.6);
  cv::Vec3f paint = jitter(g, pick(g, {{0.92f, 0.92f, 0.92f}, {0.70f, 0.10f, 0.10f},
                                       {0.10f, 0.18f, 0.45f}, {0.50f, 0.52f, 0.55f}}), 0.1);
  Eigen::Vector2d fwd(std::cos(yaw), std::sin(yaw));
  double cl = L * g.uniform(0.25, 0.45);
  return {box(c, 0.5 * L, 0.5 * W, yaw, 0.0, hull, paint, true),
          box(c - 0.12 * L * fwd, 0.5 * cl, 0.37 * W, yaw, hull, hull + g.uniform(0.8, 1.8),
              jitter(g, {0.85f, 0.85f, 0.82f}, 0.1), false)};
}

// Buoys: ~1 m, a float and a ball.
std::vector<SynthPart> buoy(Rng& g, Eigen::Vector2d c) {
  double r = g.uniform(0.35, 0.5), h = g.uniform(0.5, 0.7);
  cv::Vec3f col = pick(g, {{0.85f, 0.12f, 0.10f}, {0.10f, 0.60f, 0.20f}, {0.95f, 0.80f, 0.10f}});
  return {cylinder(c, r, 0.0, h, col, true), sphere(c, 0.6 * r, h + 0.45 * r, col)};
}

double bound_radius(const std::vector<SynthPart>& parts, const Eigen::Vector2d& c) {
  double b = 0;
  for (auto& p : parts) {
    double e = p.shape == SynthShape::Box ? std::hypot(p.half_length, p.half_width) : p.radius;
    b = std::max(b, (p.centre - c).norm() + e);
  }
  return b;
}

}  // namespace synth_detail

Eigen::Vector2d footprint_contact(const std::vector<SynthPart>& parts) {
  Eigen::Vector2d best(0, 0);
  double bd = std::numeric_limits<double>::infinity();
  for (auto& p : parts) {
    if (!p.grounded) continue;
    Eigen::Vector2d q;
    if (p.shape == SynthShape::Box) {
      // Nadir in the box frame, clamped into the rectangle, back to ground.
      double c = std::cos(p.yaw), s = std::sin(p.yaw);
      Eigen::Vector2d o = -p.centre;
      double lx = std::clamp(c * o.x() + s * o.y(), -p.half_length, p.half_length);
      double ly = std::clamp(-s * o.x() + c * o.y(), -p.half_width, p.half_width);
      q = p.centre + Eigen::Vector2d(c * lx - s * ly, s * lx + c * ly);
    } else {
      double n = p.centre.norm();
      q = n <= p.radius ? Eigen::Vector2d(0, 0) : Eigen::Vector2d(p.centre * (1 - p.radius / n));
    }
    if (q.norm() < bd) {
      bd = q.norm();
      best = q;
    }
  }
  OD_CHECK(std::isfinite(bd), "synthetic object without a grounded part");
  return best;
}

SynthPreset synth_preset(const std::string& name, int imgsz) {
  OD_CHECK(imgsz >= 32, "synth: --imgsz must be at least 32, got ", imgsz);
  SynthPreset p;
  p.name = name;
  Calibration& c = p.nominal;
  c.width = c.height = imgsz;
  c.cx = c.cy = 0.5 * imgsz;
  const double R = kCircleFill * imgsz;  // image-circle radius
  if (name == "loaf") {
    p.names = {"person"};
    p.d_max = 36;
    p.fov_deg = 200;
    std::vector<double> th, r;
    for (int d = 0; d <= 100; d += 5) {
      th.push_back(d * kDeg);
      r.push_back(loaf_r_mm(d * kDeg));
    }
    c.lens = Lens::table(th, r, loaf_r_mm(100 * kDeg) / R);
    c.camera_height = 5.0;
  } else if (name == "ulm") {
    p.names = {"person", "car"};
    p.d_max = 12;
    p.fov_deg = 200;
    std::array<double, 4> k{-0.012, 0.0009, 0, 0};
    double t = 100 * kDeg, t2 = t * t;
    c.lens = Lens::kannala_brandt(R / (t * (1 + k[0] * t2 + k[1] * t2 * t2)), k);
    c.camera_height = 3.0;
  } else if (name == "boat") {
    p.names = {"boat", "buoy"};
    p.d_max = 300;
    p.fov_deg = 190;
    c.lens = Lens::equisolid(R / (2 * std::sin(0.5 * 95 * kDeg)));
    c.camera_height = 6.0;
  } else {
    throw Error("synth: unknown preset '" + name + "' (expected loaf, ulm or boat)");
  }
  return p;
}

SynthPreset synth_preset(const SynthOptions& o) {
  SynthPreset p = synth_preset(o.preset, o.imgsz);
  if (!o.height_range.empty()) {
    OD_CHECK(o.height_range.size() == 2 && o.height_range[0] > 0 && o.height_range[1] >= o.height_range[0],
             "synth: height range must be lo,hi with 0 < lo <= hi");
    p.nominal.camera_height = 0.5 * (o.height_range[0] + o.height_range[1]);
  }
  if (!o.lens.empty()) {
    // Same image circle at the same half field of view as the preset's lens.
    const double R = kCircleFill * o.imgsz, half = 0.5 * p.fov_deg * kDeg;
    if (o.lens == "equidistant") p.nominal.lens = Lens::equidistant(R / half);
    else if (o.lens == "equisolid") p.nominal.lens = Lens::equisolid(R / (2 * std::sin(0.5 * half)));
    else if (o.lens == "stereographic") p.nominal.lens = Lens::stereographic(R / (2 * std::tan(0.5 * half)));
    else throw Error("synth: unknown --lens '" + o.lens + "' (expected equidistant, equisolid or stereographic)");
  }
  return p;
}

namespace {

// Camera pose and principal-point shift of one image.
struct Rig {
  geometry::Pose pose;
  double dcx = 0, dcy = 0;
};

// The preset's rig perturbed by `k`, and the scene's ground, condition and haze.
Rig sample_rig(const SynthPreset& p, int index, double k, double px_scale, Rng& g, SynthScene& s) {
  Rig rig;
  geometry::Pose& pose = rig.pose;
  rig.dcx = k * g.uniform(-3, 3) * px_scale;
  rig.dcy = k * g.uniform(-3, 3) * px_scale;
  if (p.name == "loaf") {
    pose.height = p.nominal.camera_height + k * g.uniform(-3, 3);  // 2–8 m
    pose.pitch = k * g.normal(0, 0.7 * kDeg);
    pose.roll = k * g.normal(0, 0.7 * kDeg);
    s.ground = g.uniform() < 0.6 ? SynthGround::Grass : SynthGround::Asphalt;
    s.condition = "static";
    s.haze_m = 700;
  } else if (p.name == "ulm") {
    rig.dcx *= 2.0 / 3.0, rig.dcy *= 2.0 / 3.0;
    pose.height = p.nominal.camera_height + k * std::clamp(g.normal(0, 0.03), -0.1, 0.1);
    pose.pitch = k * g.normal(0, 0.8 * kDeg);
    pose.roll = k * g.normal(0, 0.8 * kDeg);
    pose.yaw = k * g.normal(0, 1.0 * kDeg);
    s.ground = SynthGround::Road;
    s.condition = "moving";
    s.haze_m = 500;
  } else {
    rig.dcx *= 2.0 / 3.0, rig.dcy *= 2.0 / 3.0;
    bool dynamic = (index + index / 10) % 2 == 1;  // alternates inside every split
    double a = dynamic ? 5.0 : 1.0;
    pose.height = p.nominal.camera_height + k * std::clamp(g.normal(0, dynamic ? 0.4 : 0.1), -1.0, 1.0);
    pose.pitch = k * g.normal(0, a * kDeg);
    pose.roll = k * g.normal(0, a * kDeg);
    s.ground = SynthGround::Water;
    s.condition = dynamic ? "dynamic" : "steady";
    s.haze_m = 3000;
  }
  return rig;
}

// Rig-range options: a stream of their own, always five draws, so that the
// scene's other draws do not move.
void apply_rig_options(const SynthOptions& o, int index, uint64_t tag, double px_scale, Rig& r) {
  Rng rig(mix_seed(o.seed, uint64_t(index), tag + 100));
  const double hu = rig.uniform(), pn = rig.normal(0, 1), rn = rig.normal(0, 1);
  const double xu = rig.uniform(-1, 1), yu = rig.uniform(-1, 1);
  if (!o.height_range.empty()) r.pose.height = o.height_range[0] + hu * (o.height_range[1] - o.height_range[0]);
  if (o.tilt_deg >= 0) {
    r.pose.pitch = std::clamp(pn, -3.0, 3.0) * o.tilt_deg * kDeg;
    r.pose.roll = std::clamp(rn, -3.0, 3.0) * o.tilt_deg * kDeg;
  }
  if (o.pp_shift_px >= 0) r.dcx = xu * o.pp_shift_px * px_scale, r.dcy = yu * o.pp_shift_px * px_scale;
}

// Adds objects to the scene where they overlap nothing placed so far.
struct ScenePlacer {
  const SynthPreset& p;
  Rng& g;
  SynthScene& s;
  Placer placer;

  // Kept only when free and its contact distance lies in [d_min, d_max].
  bool add(int cls, std::vector<SynthPart> parts, const Eigen::Vector2d& c, double d_min) {
    double br = bound_radius(parts, c);
    if (!placer.free(c, br, 0.3)) return false;
    Eigen::Vector2d contact = footprint_contact(parts);
    double d = contact.norm();
    if (d < d_min || d > p.d_max) return false;
    placer.taken.emplace_back(c, br);
    s.objects.push_back(SynthObject{cls, std::move(parts), contact, d});
    return true;
  }
  // Objects are placed by their contact distance, uniform in [d_min, d_max]
  // (every distance bin gets its share), at a uniform azimuth.
  Eigen::Vector2d polar(double d_min, double extra) {
    double d = g.uniform(d_min, p.d_max), phi = g.uniform(0, 2 * kPi);
    return Eigen::Vector2d((d + extra) * std::cos(phi), (d + extra) * std::sin(phi));
  }
};

// Attempts per object before it is given up.
constexpr int kTries = 40;

void place_loaf(ScenePlacer& sp) {
  Rng& g = sp.g;
  int n = 1 + g.index(12);
  for (int i = 0; i < n; ++i)
    for (int t = 0; t < kTries; ++t) {
      Eigen::Vector2d c = sp.polar(0.5, 0.19);
      if (sp.add(0, person(g, c), c, 0.3)) break;
    }
}

void place_ulm(ScenePlacer& sp) {
  const SynthPreset& p = sp.p;
  Rng& g = sp.g;
  // Ego car under the camera in the lane y = 0; a second lane at y = 3.5.
  sp.s.props = car(g, {0, 0}, 0);
  sp.placer.taken.emplace_back(Eigen::Vector2d(0, 0), 2.6);
  int ncar = g.index(4), nped = 1 + g.index(7);
  for (int i = 0; i < ncar; ++i)
    for (int t = 0; t < kTries; ++t) {
      double lane = g.uniform() < 0.5 ? 0.0 : 3.5;
      double yaw = (lane == 0.0 || g.uniform() < 0.3 ? 0.0 : kPi) + g.normal(0, 3 * kDeg);
      Eigen::Vector2d c(g.uniform(-p.d_max - 2, p.d_max + 2), lane + g.normal(0, 0.2));
      if (sp.add(1, car(g, c, yaw), c, 1.0)) break;
    }
  for (int i = 0; i < nped; ++i)
    for (int t = 0; t < kTries; ++t) {
      Eigen::Vector2d c;
      if (g.uniform() < 0.8) {  // on a sidewalk
        double side = g.uniform() < 0.5 ? g.uniform(-3.9, -2.0) : g.uniform(5.5, 7.4);
        c = Eigen::Vector2d(g.uniform(-p.d_max, p.d_max), side);
      } else {
        c = sp.polar(1.5, 0.19);
      }
      if (sp.add(0, person(g, c), c, 1.0)) break;
    }
}

void place_boat(ScenePlacer& sp) {
  Rng& g = sp.g;
  sp.s.props = {box({0, 0}, 5.0, 1.7, 0.0, 0.0, 1.0, {0.80f, 0.80f, 0.78f}, true)};  // own deck
  sp.placer.taken.emplace_back(Eigen::Vector2d(0, 0), 5.5);
  int nboat = 1 + g.index(6), nbuoy = g.index(7);
  for (int i = 0; i < nboat; ++i)
    for (int t = 0; t < kTries; ++t) {
      Eigen::Vector2d c = sp.polar(8.0, 3.0);
      if (sp.add(0, boat(g, c, g.uniform(0, 2 * kPi)), c, 6.0)) break;
    }
  for (int i = 0; i < nbuoy; ++i)
    for (int t = 0; t < kTries; ++t) {
      Eigen::Vector2d c = sp.polar(6.0, 0.45);
      if (sp.add(1, buoy(g, c), c, 6.0)) break;
    }
}

}  // namespace

SynthScene sample_synth_scene(const SynthPreset& p, const SynthOptions& o, int index) {
  uint64_t tag = p.name == "loaf" ? 1 : p.name == "ulm" ? 2 : 3;
  Rng g(mix_seed(o.seed, uint64_t(index), tag));
  const double k = std::max(0.0, o.perturb);
  const double px_scale = o.imgsz / 512.0;
  SynthScene s;
  s.fov_deg = p.fov_deg;
  s.texture_seed = g.next();
  Rig rig = sample_rig(p, index, k, px_scale, g, s);
  apply_rig_options(o, index, tag, px_scale, rig);
  s.camera = geometry::Camera(p.nominal.lens, p.nominal.cx + rig.dcx, p.nominal.cy + rig.dcy,
                              p.nominal.width, p.nominal.height, rig.pose);
  double elev = g.uniform(25, 70) * kDeg, az = g.uniform(0, 2 * kPi);
  s.sun = Eigen::Vector3d(std::cos(elev) * std::cos(az), std::cos(elev) * std::sin(az), -std::sin(elev));

  ScenePlacer placer{p, g, s, {}};
  if (p.name == "loaf") place_loaf(placer);
  else if (p.name == "ulm") place_ulm(placer);
  else place_boat(placer);
  return s;
}

int synth_split(int index) {
  int r = index % 10;
  return r < 8 ? 0 : r == 8 ? 1 : 2;
}

std::string synth_stem(int index) {
  return fmt::format("{:06d}", index);
}

}  // namespace omnidist::data
