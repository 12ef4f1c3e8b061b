#pragma once
// Private helpers of the synthetic generator (src/data/synth_*.cpp).
#include <cmath>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "omnidist/data/synth.hpp"

namespace omnidist::data::synth_detail {

/// SplitMix64 stream with our own distributions, so that a seed gives the
/// same scene with any standard library.
class Rng {
 public:
  explicit Rng(uint64_t seed) : s_(seed) {}
  uint64_t next() {
    uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  int index(int n) { return int(uniform() * n) % n; }
  double normal(double mean, double sd) {  // Box–Muller
    double u1 = 1.0 - uniform(), u2 = uniform();
    return mean + sd * std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

 private:
  uint64_t s_;
};

/// Visible objects of a render from its object-id buffer (one int16 per
/// supersample: the scene object index, -1 for none): tight boxes at
/// supersample precision, outlines, optional per-pixel coverage.
std::vector<SynthRenderedObject> extract_silhouettes(const SynthScene& s, const cv::Mat1s& ids,
                                                     int ss, bool keep_masks, int min_samples);

}  // namespace omnidist::data::synth_detail
