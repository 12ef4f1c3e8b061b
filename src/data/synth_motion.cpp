// Motion models of the synthetic sequences: ground paths, and per preset the
// objects that follow them, the staged encounters included
// (include/omnidist/data/synth_sequence.hpp).
#include <algorithm>
#include <cmath>

#include "omnidist/core/error.hpp"
#include "omnidist/core/runtime.hpp"
#include "synth_internal.hpp"
#include "synth_motion.hpp"

namespace omnidist::data::synth_detail {

GroundPath::GroundPath(const Eigen::Vector2d& p0, double heading0, double speed, double duration,
                       const Turn& turn)
    : speed_(speed) {
  const int n = int(std::ceil(std::max(duration, 0.0) / kPathSegment)) + 1;
  knots_.clear();
  Knot k{p0, heading0, 0};
  for (int j = 0; j < n; ++j) {
    k.rate = std::clamp(turn(k.p, k.heading), -kMaxTurnRate, kMaxTurnRate);
    knots_.push_back(k);
    const double t1 = (j + 1) * kPathSegment;  // the end of this segment (knot() clamps to it)
    k = Knot{position(t1), heading(t1), 0};
  }
}

const GroundPath::Knot& GroundPath::knot(double t, double& tau) const {
  const int j = std::clamp(int(std::floor(t / kPathSegment)), 0, int(knots_.size()) - 1);
  tau = t - j * kPathSegment;
  return knots_[j];
}

Eigen::Vector2d GroundPath::position(double t) const {
  double tau;
  const Knot& k = knot(t, tau);
  const double h = k.heading, w = k.rate;
  if (std::abs(w) < 1e-9) return k.p + speed_ * tau * Eigen::Vector2d(std::cos(h), std::sin(h));
  const double h1 = h + w * tau;  // an arc of radius speed / rate
  return k.p + (speed_ / w) * Eigen::Vector2d(std::sin(h1) - std::sin(h), std::cos(h) - std::cos(h1));
}

double GroundPath::heading(double t) const {
  double tau;
  const Knot& k = knot(t, tau);
  return k.heading + k.rate * tau;
}

Eigen::Vector2d GroundPath::velocity(double t) const {
  const double h = heading(t);
  return speed_ * Eigen::Vector2d(std::cos(h), std::sin(h));
}

std::vector<SynthPart> place_body(const std::vector<SynthPart>& body, const Eigen::Vector2d& p, double heading) {
  const double c = std::cos(heading), s = std::sin(heading);
  std::vector<SynthPart> out = body;
  for (SynthPart& q : out) {
    q.centre = p + Eigen::Vector2d(c * q.centre.x() - s * q.centre.y(), s * q.centre.x() + c * q.centre.y());
    q.yaw += heading;
  }
  return out;
}

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180;
// Most objects one stream of a preset spawns (long sequences: the rest never comes).
constexpr int kMaxStream = 80;

Eigen::Vector2d unit(double a) { return {std::cos(a), std::sin(a)}; }
double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

GroundPath::Turn straight() {
  return [](const Eigen::Vector2d&, double) { return 0.0; };
}

// A random walk of the heading: each segment's rate ~ N(0, sd) rad/s.
GroundPath::Turn wander(Rng& g, double sd) {
  return [&g, sd](const Eigen::Vector2d&, double) { return g.normal(0, sd); };
}

// Keeps to the line y = lane along `base` (0 or π): steers towards a heading
// that closes the lateral offset, plus a little noise.
GroundPath::Turn keep_lane(Rng& g, double lane, double base) {
  return [&g, lane, base](const Eigen::Vector2d& p, double h) {
    const double want = base - std::cos(base) * std::atan(0.8 * (p.y() - lane));
    return 0.8 * std::remainder(want - h, 2 * kPi) + g.normal(0, 0.15);
  };
}

// Adds movers; `g` draws everything in a fixed order.
struct Spawner {
  const SynthPreset& p;
  Rng& g;
  double duration;
  std::vector<Mover>& out;
  Placer placer;

  void add(int cls, std::vector<SynthPart> body, const Eigen::Vector2d& p0, double heading, double speed,
           const GroundPath::Turn& turn) {
    out.push_back(Mover{cls, std::move(body), GroundPath(p0, heading, speed, duration, turn)});
  }
  // A straight mover that is at `at` at time t.
  void through(int cls, std::vector<SynthPart> body, const Eigen::Vector2d& at, double t, double heading,
               double speed) {
    add(cls, std::move(body), at - speed * t * unit(heading), heading, speed, straight());
  }
  // A ground point at distance [lo, hi] from the nadir, uniform azimuth.
  Eigen::Vector2d polar(double lo, double hi) {
    const double r = g.uniform(lo, hi), a = g.uniform(0, 2 * kPi);
    return r * unit(a);
  }
  // A start point as polar(), clear of what was placed (the last try is taken when none is).
  Eigen::Vector2d free_point(double lo, double hi, double radius) {
    Eigen::Vector2d c;
    for (int t = 0; t < 40; ++t) {
      c = polar(lo, hi);
      if (placer.free(c, radius, 0.3)) break;
    }
    placer.taken.emplace_back(c, radius);
    return c;
  }
  double sign() { return g.uniform() < 0.5 ? 1.0 : -1.0; }
  // Staged encounters happen at about mid-sequence.
  double encounter_time() { return duration * g.uniform(0.35, 0.65); }
  double walking_speed() { return g.uniform(0.8, 1.8); }
};

// Two straight walkers whose paths cross at `at`: the first there at t, the
// second 0.6 m short of it then (a near miss; their boxes overlap).
void crossing_walkers(Spawner& s, const Eigen::Vector2d& at, double t) {
  Rng& g = s.g;
  const double ha = g.uniform(0, 2 * kPi), side = s.sign(), turn = g.uniform(70, 150) * kDeg;
  const double va = s.walking_speed(), vb = s.walking_speed();
  s.through(0, person(g, {0, 0}), at, t, ha, va);
  s.through(0, person(g, {0, 0}), at, t + 0.6 / vb, ha + side * turn, vb);
}

// People: wanderers in the view, walkers coming in from outside it, a
// crossing pair, and a walker passing behind a nearer one who walks radially
// (so stays on the same azimuth).
void spawn_loaf(Spawner& s) {
  Rng& g = s.g;
  const double dm = s.p.d_max;
  for (int i = 0, n = 2 + g.index(9); i < n; ++i) {
    const Eigen::Vector2d c = s.free_point(1.0, dm, 0.3);
    const double h = g.uniform(0, 2 * kPi), v = s.walking_speed();
    s.add(0, person(g, {0, 0}), c, h, v, wander(g, 0.3));
  }
  for (int i = 0, n = 1 + g.index(3); i < n; ++i) {
    const double v = s.walking_speed(), r = dm + g.uniform(0.5, 0.5 + 0.5 * v * s.duration);
    const Eigen::Vector2d c = s.polar(r, r), to = s.polar(0, 0.5 * dm) - c;
    s.add(0, person(g, {0, 0}), c, std::atan2(to.y(), to.x()), v, wander(g, 0.1));
  }
  const double t = s.encounter_time();
  crossing_walkers(s, s.polar(3, 0.5 * dm), t);
  const double phi = g.uniform(0, 2 * kPi), d1 = g.uniform(3, 0.3 * dm), d2 = d1 * g.uniform(1.15, 1.35) + 0.4;
  const double out = s.sign() > 0 ? 0 : kPi, side = s.sign(), v1 = s.walking_speed(), v2 = s.walking_speed();
  s.through(0, person(g, {0, 0}), (d1 + 0.19) * unit(phi), t, phi + out, v1);
  s.through(0, person(g, {0, 0}), (d2 + 0.19) * unit(phi), t, phi + side * 0.5 * kPi, v2);
}

// One oncoming car in the lane y = 3.5 (heading -x).
void oncoming_car(Spawner& s, double x, double speed) {
  const double y = 3.5 + s.g.normal(0, 0.1);
  s.add(1, car(s.g, {0, 0}, 0), {x, y}, kPi, speed, straight());
}

// Oncoming traffic in the lane y = 3.5 (one speed: no overtaking), spaced by
// gaps of 8-30 m; car 0 is at x = x0 at time t.
void car_stream(Spawner& s, double x0, double t) {
  Rng& g = s.g;
  const double v = g.uniform(3, 12), dm = s.p.d_max;
  const double first = x0 + v * t;  // car 0 at time 0; the cars behind it start further up the road (+x)
  const double last = dm + 3 + v * s.duration;
  double x = first;
  for (int k = 0; k < kMaxStream && x <= last; ++k) {
    oncoming_car(s, x, v);
    x += 4.8 + g.uniform(8, 30);
  }
  x = first;
  for (int k = 0; k < kMaxStream; ++k) {
    x -= 4.8 + g.uniform(8, 30);
    if (x < -dm - 3) break;
    oncoming_car(s, x, v);
  }
}

// People keeping to the two sidewalks (centre lines y = -2.9 and 6.45), in
// both directions, spread over the stretch they can walk into view from.
void sidewalk_walkers(Spawner& s) {
  Rng& g = s.g;
  const double reach = s.p.d_max + 1.8 * s.duration;
  for (double walk : {-2.9, 6.45}) {
    const int n = std::min(kMaxStream, int(std::lround(g.uniform(0.08, 0.2) * 2 * reach)));
    for (int i = 0; i < n; ++i) {
      const double base = s.sign() > 0 ? 0 : kPi, lane = walk + g.uniform(-0.6, 0.6);
      const double x = g.uniform(-reach, reach), h = base + g.normal(0, 0.1), v = s.walking_speed();
      s.add(0, person(g, {0, 0}), {x, lane}, h, v, keep_lane(g, lane, base));
    }
  }
}

// The ego car stands in the lane y = 0: oncoming cars in the lane y = 3.5, at
// times a car ahead driving away, people on the sidewalks; staged: two walkers
// passing each other on a sidewalk, and one walking behind the oncoming car 0
// (the car hides the lower body).
void spawn_ulm(Spawner& s) {
  Rng& g = s.g;
  const double t = s.encounter_time(), x_car = g.uniform(-4, 4);
  car_stream(s, x_car, t);
  if (g.uniform() < 0.5) {
    const double x = g.uniform(6, 9), y = g.normal(0, 0.1), v = g.uniform(3, 12);
    s.add(1, car(g, {0, 0}, 0), {x, y}, 0, v, straight());
  }
  sidewalk_walkers(s);
  const double walk = g.uniform() < 0.5 ? -2.9 : 6.45, x = g.uniform(-6, 6), lag = g.uniform(0.2, 0.5);
  const double va = s.walking_speed(), vb = s.walking_speed();
  s.through(0, person(g, {0, 0}), {x, walk + 0.35}, t, 0, va);
  s.through(0, person(g, {0, 0}), {x, walk - 0.35}, t + lag, kPi, vb);
  const double y = 6.45 + g.uniform(-0.3, 0.3), h = s.sign() > 0 ? 0 : kPi, v = s.walking_speed();
  s.through(0, person(g, {0, 0}), {x_car * y / 3.5, y}, t, h, v);
}

// A straight boat course from `c` that keeps 15 m plus half a hull off the
// own boat. `inward_to` > 0: one that comes closer, passing the own boat at
// most that far off; < 0: one that moves away; 0: either (drawn until one
// keeps clear; the last try is taken).
double boat_heading(Rng& g, const Eigen::Vector2d& c, double half_length, double inward_to) {
  const double at = std::atan2(c.y(), c.x()), keep = 15 + half_length;
  if (inward_to > 0) {  // turned off the line to the own boat by asin(pass / |c|)
    const double pass = g.uniform(keep, std::max(keep, inward_to)), side = g.uniform() < 0.5 ? 1.0 : -1.0;
    return at + kPi + side * std::asin(std::min(1.0, pass / c.norm()));
  }
  if (inward_to < 0) return at + g.uniform(-0.25, 0.25) * kPi;  // within 45° of straight out
  double h = 0;
  for (int t = 0; t < 40; ++t) {
    h = g.uniform(0, 2 * kPi);
    if (c.dot(unit(h)) >= 0 || std::abs(cross(c, unit(h))) >= keep) break;
  }
  return h;
}

// A boat under way at `speed` from a free point at [lo, hi] m (`inward_to`: boat_heading's).
void boat_under_way(Spawner& s, double lo, double hi, double inward_to, double speed) {
  auto body = boat(s.g, {0, 0}, 0);
  const double hl = body[0].half_length;
  const Eigen::Vector2d c = s.free_point(lo, hi, hl);
  const double h = boat_heading(s.g, c, hl, inward_to);
  s.add(0, std::move(body), c, h, speed, straight());
}

// Two boats at one speed crossing at `at`: the first there at t, the second
// so much later that they pass a little over a hull length apart; and one
// passing just behind an anchored one at time t.
void boat_encounters(Spawner& s, double t) {
  Rng& g = s.g;
  auto a = boat(g, {0, 0}, 0), b = boat(g, {0, 0}, 0);
  const Eigen::Vector2d at = s.polar(30, 100);
  // Both courses keep 15 m plus half a hull off the own boat (the last try is taken).
  const double keep = 15 + std::max(a[0].half_length, b[0].half_length);
  double ha = 0, side = 1, turn = 0;
  for (int k = 0; k < 40; ++k) {
    ha = g.uniform(0, 2 * kPi);
    side = s.sign();
    turn = g.uniform(60, 120) * kDeg;
    if (std::abs(cross(at, unit(ha))) >= keep && std::abs(cross(at, unit(ha + side * turn))) >= keep) break;
  }
  const double v = g.uniform(1, 8);
  // Two paths crossing at angle γ, run lag apart, come v·lag·cos(γ/2) close.
  const double miss = 0.6 * (a[0].half_length + b[0].half_length) + 1;
  const double lag = miss / (v * std::cos(0.5 * turn));
  s.through(0, std::move(a), at, t, ha, v);
  s.through(0, std::move(b), at, t + lag, ha + side * turn, v);
  // The far boat runs across the line of sight just beyond the anchored one,
  // inside the ground it hides: (d1 + reach)·hull / (h - hull) >= 25·0.8/5.2 m deep,
  // more than the gap.
  auto near = boat(g, {0, 0}, 0), far = boat(g, {0, 0}, 0);
  const double phi = g.uniform(0, 2 * kPi), d1 = g.uniform(25, 60), yaw = g.uniform(0, 2 * kPi);
  const double reach = std::abs(near[0].half_length * std::cos(yaw - phi)) +
                       std::abs(near[0].half_width * std::sin(yaw - phi));  // radial half extent
  const double d2 = d1 + reach + far[0].half_width + g.uniform(0.5, 2.5);
  s.add(0, std::move(near), d1 * unit(phi), yaw, 0, straight());
  const double across = s.sign() * 0.5 * kPi, vf = g.uniform(1, 8);
  s.through(0, std::move(far), d2 * unit(phi), t, phi + across, vf);
}

// Boats under way and at anchor, buoys, a boat coming in from beyond d_max and
// one heading out past it, and the staged encounters; nothing starts on the own deck.
void spawn_boat(Spawner& s) {
  Rng& g = s.g;
  const double dm = s.p.d_max;
  s.placer.taken.emplace_back(Eigen::Vector2d(0, 0), 5.5);
  for (int i = 0, n = 2 + g.index(4); i < n; ++i) boat_under_way(s, 20, 0.8 * dm, 0, g.uniform(1, 8));
  for (int i = 0, n = 1 + g.index(2); i < n; ++i) {
    auto body = boat(g, {0, 0}, 0);
    const Eigen::Vector2d c = s.free_point(15, 120, body[0].half_length);
    const double yaw = g.uniform(0, 2 * kPi);
    s.add(0, std::move(body), c, yaw, 0, straight());
  }
  for (int i = 0, n = 1 + g.index(4); i < n; ++i) {
    const Eigen::Vector2d c = s.free_point(8, 60, 0.5);
    s.add(1, buoy(g, {0, 0}), c, 0, 0, straight());
  }
  const double v = g.uniform(1, 8), far = dm + g.uniform(5, 5 + 0.5 * v * s.duration);
  boat_under_way(s, far, far, 0.5 * dm, v);
  const double vo = g.uniform(1, 8), edge = dm - g.uniform(5, 5 + 0.5 * vo * s.duration);
  boat_under_way(s, std::max(edge, 20.0), std::max(edge, 20.0), -1, vo);
  boat_encounters(s, s.encounter_time());
}

}  // namespace

std::vector<Mover> sample_movers(const SynthPreset& p, uint64_t seed, double duration) {
  // Streams of their own: the still images use tags 1-3 and 101-103.
  Rng g(mix_seed(seed, 0, p.name == "loaf" ? 201 : p.name == "ulm" ? 202 : 203));
  std::vector<Mover> out;
  Spawner s{p, g, duration, out, {}};
  if (p.name == "loaf") spawn_loaf(s);
  else if (p.name == "ulm") spawn_ulm(s);
  else if (p.name == "boat") spawn_boat(s);
  else throw Error("synth: no motion model for preset '" + p.name + "'");
  return out;
}

}  // namespace omnidist::data::synth_detail
