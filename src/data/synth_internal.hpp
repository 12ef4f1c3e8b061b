#pragma once
// Private helpers of the synthetic generator (src/data/synth_*.cpp).
#include <cmath>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <string>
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

/// Object builders (parts in ground coordinates around `c`; `yaw`: heading of
/// the long axis, radians): the preset scenes' people, cars, boats and buoys.
std::vector<SynthPart> person(Rng& g, Eigen::Vector2d c);
std::vector<SynthPart> car(Rng& g, Eigen::Vector2d c, double yaw);
std::vector<SynthPart> boat(Rng& g, Eigen::Vector2d c, double yaw);
std::vector<SynthPart> buoy(Rng& g, Eigen::Vector2d c);
/// Radius around `c` (ground plane) that holds every part.
double bound_radius(const std::vector<SynthPart>& parts, const Eigen::Vector2d& c);

/// Ground discs taken by placed objects.
struct Placer {
  std::vector<std::pair<Eigen::Vector2d, double>> taken;  // centre, bound radius
  bool free(const Eigen::Vector2d& c, double r, double margin) const {
    for (auto& [o, ro] : taken)
      if ((o - c).norm() < r + ro + margin) return false;
    return true;
  }
};

/// Visible objects of a render from its object-id buffer (one int16 per
/// supersample: the scene object index, -1 for none): tight boxes at
/// supersample precision, outlines, optional per-pixel coverage.
std::vector<SynthRenderedObject> extract_silhouettes(const SynthScene& s, const cv::Mat1s& ids,
                                                     int ss, bool keep_masks, int min_samples);

/// Encodes `image` by the path's extension (.png fast, .jpg quality 95) and writes it atomically.
void write_image_file(const std::string& path, const cv::Mat& image);
/// A non-empty `out` is refused (an InputError naming --out and --overwrite)
/// unless `overwrite`; then `entries` (what a `what` there holds) are removed.
void clear_output_folder(const std::string& out, bool overwrite, const std::string& what,
                         std::initializer_list<const char*> entries);
/// Render threads for `n` items: `requested` when > 0, else cores + 1 (hides fsync waits), at most n.
int default_workers(int requested, int n);
/// Runs fn(0..n-1) on `workers` threads, with a progress bar unless `progress_label`
/// is empty; the first failure stops the others and is rethrown.
void for_each_index(int n, int workers, const std::string& progress_label, const std::string& unit,
                    const std::function<void(int)>& fn);

}  // namespace omnidist::data::synth_detail
