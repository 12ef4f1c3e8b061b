// `omnidist synth`; its usage text (kUsage, below) is what `omnidist synth --help` prints.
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
  omnidist::data::SynthOptions o;
  o.preset = a.require("preset");
  o.n = a.get_int("n", 100);
  o.seed = uint64_t(a.get_int("seed", 0));
  o.out = a.require("out");
  o.imgsz = a.get_int("imgsz", 512);
  o.perturb = a.get_double("perturb", 1.0);
  o.supersample = a.get_int("supersample", 2);
  o.workers = a.get_int("workers", 0);
  o.ext = a.get("format", "png");
  o.progress = !a.flag("quiet");
  if (auto r = a.opt("height-range")) o.height_range = parse_range(*r);
  o.tilt_deg = a.get_double("tilt-deg", -1);
  o.pp_shift_px = a.get_double("pp-shift", -1);
  o.lens = a.get("lens", "");
  a.finish();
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

const char* const kUsage = R"(omnidist synth --preset loaf|ulm|boat --n N --seed S --out DIR [--imgsz 512]
               [--perturb 1] [--supersample 2] [--workers N] [--format png|jpg]
               [--height-range LO,HI] [--tilt-deg SD] [--pp-shift PX]
               [--lens equidistant|equisolid|stereographic]
  Rig range (generalization study): each option replaces the preset's per-image
  draw; --height-range also sets calibration.yaml's nominal height to its midpoint,
  --lens the calibrated lens (same image circle and field of view).
)";
}  // namespace

OD_COMMAND(synth, "render a synthetic 360-degree fisheye dataset (--preset loaf|ulm|boat)", kUsage,
           run_synth);
