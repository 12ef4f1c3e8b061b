#pragma once
// `omnidist synth`: a synthetic 360° fisheye dataset (data/synth.hpp) or a
// MOTChallenge-style sequence (data/synth_sequence.hpp) from a preset.
#include <optional>
#include <string>

#include "omnidist/data/synth.hpp"
#include "omnidist/data/synth_sequence.hpp"

namespace omnidist::engine {

struct SynthRequest {
  data::SynthOptions still;              ///< preset, seed, out, size, workers, and the stills' rig options
  data::SynthSequenceOptions sequence;   ///< frames, fps, camera motion (the rest from `still`)
  bool is_sequence = false;
  std::optional<std::string> format;     ///< png | jpg (default: png; jpg for a sequence)
  std::optional<std::string> height_range;  ///< "LO,HI": camera height uniform in [LO, HI] m (stills)
};
/// Renders what `r` asks for; the one-line summary (counts, time, rate, folder).
std::string run_synth(const SynthRequest& r);

}  // namespace omnidist::engine
