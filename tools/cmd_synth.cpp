// `omnidist synth`; `omnidist synth --help` lists the flags declared below, then kMore.
#include <cstdio>

#include "cli.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/data/synth.hpp"

namespace {

// "2,5" → {2, 5}.
std::vector<double> parse_range(const std::string& v) {
  auto c = v.find(',');
  if (c == std::string::npos) throw omnidist::Error("synth: --height-range wants LO,HI, got '" + v + "'");
  return {std::stod(v.substr(0, c)), std::stod(v.substr(c + 1))};
}

int run_synth(omnidist::cli::Args& a) {
  omnidist::data::SynthOptions o;  // its defaults are the flags' defaults
  std::optional<std::string> range;
  bool quiet = false;
  a.option("--preset", o.preset, "loaf | ulm | boat")->required();
  a.option("--n", o.n, "images");
  a.option("--seed", o.seed, "seed (the same seed gives the same dataset)");
  a.option("--out", o.out, "dataset folder to write")->required();
  a.option("--imgsz", o.imgsz, "image size (square)");
  a.option("--perturb", o.perturb, "scale of the per-image rig variation (0: none)");
  a.option("--supersample", o.supersample, "rays per pixel side (2 = 2x2)");
  a.option("--workers", o.workers, "render threads (0: cores + 1)");
  a.option("--format", o.ext, "png | jpg");
  a.flag("--quiet", quiet, "no progress bar");
  a.flag("--overwrite", o.overwrite, "replace the dataset in a non-empty --out");
  a.option("--height-range", range, "LO,HI: camera height uniform in [LO, HI] m");
  a.option("--tilt-deg", o.tilt_deg, "pitch and roll ~ N(0, SD degrees) (-1: the preset's)");
  a.option("--pp-shift", o.pp_shift_px, "principal point offset uniform in +-PX at 512 px (-1: the preset's)");
  a.option("--lens", o.lens, "equidistant | equisolid | stereographic (default: the preset's)");
  a.parse();
  o.progress = !quiet;
  if (range) o.height_range = parse_range(*range);
  // synth reads no config: a stray positional or key=value would be silently ignored.
  if (!a.positionals().empty() || !a.user_overrides().empty())
    throw omnidist::Error("synth: unexpected argument '" +
                          (a.positionals().empty() ? a.user_overrides()[0] : a.positionals()[0]) +
                          "' (synth takes only --flags; see omnidist synth --help)");
  auto s = omnidist::data::generate_synth_dataset(o);
  std::printf("%d images, %d objects, %.1f s, %.2f images/s -> %s\n", s.images, s.objects,
              s.seconds, s.images_per_s, o.out.c_str());
  return 0;
}

const char* const kMore = R"(
  Rig range (generalization study): each option replaces the preset's per-image
  draw; --height-range also sets calibration.yaml's nominal height to its midpoint,
  --lens the calibrated lens (same image circle and field of view).
)";
}  // namespace

OD_COMMAND(synth, "render a synthetic 360-degree fisheye dataset (--preset loaf|ulm|boat)", kMore,
           run_synth);
