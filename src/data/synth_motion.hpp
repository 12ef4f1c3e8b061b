#pragma once
// Private motion models of the synthetic sequences (src/data/synth_motion.cpp):
// ground paths as functions of continuous time and the preset's movers.
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <vector>

#include "omnidist/data/synth.hpp"

namespace omnidist::data::synth_detail {

/// Heading rates are held for this long (s), then chosen anew.
constexpr double kPathSegment = 1.0;
/// Largest heading rate of any path (rad/s).
constexpr double kMaxTurnRate = 1.0;

/// A path on the ground plane at constant speed whose heading rate is constant
/// over each kPathSegment: positions are integrated exactly (arcs), so position
/// and velocity are continuous functions of time. Before 0 and after the last
/// segment the first and last segments are extended.
class GroundPath {
 public:
  /// Heading rate of the next segment from the position and heading at its start.
  using Turn = std::function<double(const Eigen::Vector2d& position, double heading)>;
  GroundPath() = default;
  GroundPath(const Eigen::Vector2d& p0, double heading0, double speed, double duration, const Turn& turn);
  Eigen::Vector2d position(double t) const;
  double heading(double t) const;
  Eigen::Vector2d velocity(double t) const;
  double speed() const { return speed_; }

 private:
  struct Knot {
    Eigen::Vector2d p;
    double heading, rate;
  };
  const Knot& knot(double t, double& tau) const;
  std::vector<Knot> knots_{Knot{{0, 0}, 0, 0}};
  double speed_ = 0;
};

/// One object of a sequence: its body around the ground origin with its long
/// axis along +x, and its path (the body's origin follows it, the long axis
/// its heading).
struct Mover {
  int cls = 0;
  std::vector<SynthPart> body;
  GroundPath path;
};

/// `body` moved to ground point `p` and turned to `heading`.
std::vector<SynthPart> place_body(const std::vector<SynthPart>& body, const Eigen::Vector2d& p, double heading);

/// The preset's movers over [0, duration] seconds, a function of (preset, seed, duration).
std::vector<Mover> sample_movers(const SynthPreset& p, uint64_t seed, double duration);

}  // namespace omnidist::data::synth_detail
