// Synthetic sequences: the moving world (objects on their paths, the boat
// camera's motion) and its scene at any instant; writing the MOTChallenge
// folder is in synth_sequence_write.cpp.
#include <cmath>
#include <cstring>

#include "omnidist/core/error.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/data/synth_sequence.hpp"
#include "synth_internal.hpp"
#include "synth_motion.hpp"

namespace omnidist::data {
namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180;
constexpr double kMaxDuration = 600;  // seconds
constexpr double kMaxFps = 1000;

// a·sin(2πt/period + phase)
struct Oscillation {
  double amp = 0, period = 1, phase = 0;
  double at(double t) const { return amp * std::sin(2 * kPi * t / period + phase); }
};

Oscillation oscillation(synth_detail::Rng& g, double amp_lo, double amp_hi, double period_lo, double period_hi) {
  Oscillation o;
  o.amp = g.uniform(amp_lo, amp_hi);
  o.period = g.uniform(period_lo, period_hi);
  o.phase = g.uniform(0, 2 * kPi);
  return o;
}

}  // namespace

void check_synth_sequence_options(const SynthSequenceOptions& o) {
  if (o.preset != "loaf" && o.preset != "ulm" && o.preset != "boat")
    throw Error("synth: --preset must be loaf, ulm or boat, got '" + o.preset + "'");
  OD_CHECK(o.frames >= 1, "synth: --frames must be at least 1, got ", o.frames);
  OD_CHECK(std::isfinite(o.fps) && o.fps > 0 && o.fps <= kMaxFps, "synth: --fps must be in (0, ", kMaxFps,
           "], got ", o.fps);
  OD_CHECK(o.frames / o.fps <= kMaxDuration, "synth: --frames ", o.frames, " at --fps ", o.fps, " make ",
           o.frames / o.fps, " s; a sequence lasts at most ", kMaxDuration, " s");
  OD_CHECK(o.imgsz >= 32, "synth: --imgsz must be at least 32, got ", o.imgsz);
  OD_CHECK(o.supersample >= 1 && o.supersample <= 8, "synth: --supersample must be in 1..8, got ", o.supersample);
  OD_CHECK(o.ext == "jpg" || o.ext == "png", "synth: --format must be jpg or png, got '", o.ext, "'");
  OD_CHECK(o.camera_motion >= 0 && o.camera_motion <= 5, "synth: --camera-motion must be in [0, 5], got ",
           o.camera_motion);
}

struct SynthSequence::World {
  SynthSequenceOptions o;
  SynthPreset preset;
  SynthScene base;  // ground, sun, haze, props and the nominal camera; no objects
  std::vector<synth_detail::Mover> movers;
  bool rig_moves = false;
  Oscillation pitch, roll, heave;  // rad, rad, m
};

SynthSequence::SynthSequence(const SynthSequenceOptions& o) {
  check_synth_sequence_options(o);
  auto w = std::make_shared<World>();
  w->o = o;
  SynthOptions still;
  still.preset = o.preset;
  still.seed = o.seed;
  still.imgsz = o.imgsz;
  still.perturb = 0;  // the nominal rig of calibration.yaml
  w->preset = synth_preset(still);
  w->base = sample_synth_scene(w->preset, still, 0);
  w->base.objects.clear();
  w->movers = synth_detail::sample_movers(w->preset, o.seed, o.frames / o.fps);
  if (o.preset == "boat") {
    synth_detail::Rng g(mix_seed(o.seed, 0, 204));  // after the movers' streams (201-203)
    w->rig_moves = true;
    w->pitch = oscillation(g, 1.5 * kDeg, 4 * kDeg, 3, 7);
    w->roll = oscillation(g, 2 * kDeg, 6 * kDeg, 4, 9);
    w->heave = oscillation(g, 0.1, 0.4, 3, 6);
    for (Oscillation* osc : {&w->pitch, &w->roll, &w->heave}) osc->amp *= o.camera_motion;
    w->rig_moves = o.camera_motion > 0;
    w->base.condition = o.camera_motion > 0 ? "dynamic" : "steady";
  }
  world_ = std::move(w);
}

const SynthPreset& SynthSequence::preset() const { return world_->preset; }
const std::string& SynthSequence::condition() const { return world_->base.condition; }
int SynthSequence::frames() const { return world_->o.frames; }
double SynthSequence::fps() const { return world_->o.fps; }
double SynthSequence::frame_time(int f) const { return f / world_->o.fps; }
int SynthSequence::object_count() const { return int(world_->movers.size()); }

geometry::Pose SynthSequence::camera_pose(double t) const {
  geometry::Pose pose = world_->base.camera.pose();
  if (world_->rig_moves) {
    pose.pitch += world_->pitch.at(t);
    pose.roll += world_->roll.at(t);
    pose.height += world_->heave.at(t);
  }
  return pose;
}

namespace {

// A mover's body and state at time t. A footprint either translates (cars,
// boats) or turns about the centre of a round one (people), so the range rate
// is the velocity along the contact direction: d'(t) = (q / |q|) · v, q the
// contact point (the gradient of the distance to a translated convex set).
SynthObjectState mover_state(const synth_detail::Mover& m, int index, double t, double d_max,
                             std::vector<SynthPart>& parts) {
  SynthObjectState s;
  s.object = index;
  s.cls = m.cls;
  s.position = m.path.position(t);
  s.velocity = m.path.velocity(t);
  s.heading = m.path.heading(t);
  s.speed = m.path.speed();
  parts = synth_detail::place_body(m.body, s.position, s.heading);
  s.contact = footprint_contact(parts);
  s.distance = s.contact.norm();
  s.range_rate = s.distance > 0 ? s.contact.dot(s.velocity) / s.distance : 0.0;
  s.in_view = s.distance <= d_max;
  return s;
}

}  // namespace

std::vector<SynthObjectState> SynthSequence::states(double t) const {
  std::vector<SynthObjectState> out;
  std::vector<SynthPart> parts;
  for (size_t k = 0; k < world_->movers.size(); ++k)
    out.push_back(mover_state(world_->movers[k], int(k), t, world_->preset.d_max, parts));
  return out;
}

SynthScene SynthSequence::scene(double t, std::vector<int>* objects) const {
  const World& w = *world_;
  SynthScene s = w.base;
  s.camera = w.base.camera.with_pose(camera_pose(t));
  // The ground texture stays (low 32 bits); the sensor noise changes every instant (high 32 bits).
  uint64_t bits;
  std::memcpy(&bits, &t, sizeof bits);
  s.texture_seed = (w.base.texture_seed & 0xffffffffull) | (mix_seed(w.base.texture_seed, bits) << 32);
  if (objects) objects->clear();
  std::vector<SynthPart> parts;
  for (size_t k = 0; k < w.movers.size(); ++k) {
    const SynthObjectState st = mover_state(w.movers[k], int(k), t, w.preset.d_max, parts);
    if (!st.in_view) continue;
    s.objects.push_back(SynthObject{st.cls, std::move(parts), st.contact, st.distance});
    if (objects) objects->push_back(int(k));
  }
  return s;
}

}  // namespace omnidist::data
