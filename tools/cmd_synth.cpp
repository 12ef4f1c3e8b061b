// `omnidist synth`; `omnidist synth --help` lists the flags declared below, then kMore.
#include <cstdio>

#include "cli.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/engine/synth_command.hpp"

namespace {

const char* const kStill = "Still datasets";
const char* const kSequence = "Sequences (--sequence)";

void reject_extra_words(const omnidist::cli::Args& a) {
  // synth reads no config: a stray positional or key=value would be silently ignored.
  if (!a.positionals().empty() || !a.user_overrides().empty())
    throw omnidist::Error("synth: unexpected argument '" +
                          (a.positionals().empty() ? a.user_overrides()[0] : a.positionals()[0]) +
                          "' (synth takes only --flags; see omnidist synth --help)");
}

int run_synth(omnidist::cli::Args& a) {
  omnidist::engine::SynthRequest r;  // its defaults are the flags' defaults
  auto& o = r.still;
  auto& so = r.sequence;
  bool quiet = false;
  a.option("--preset", o.preset, "loaf | ulm | boat")->required();
  a.option("--seed", o.seed, "seed (the same seed gives the same dataset)");
  a.option("--out", o.out, "dataset (or sequence) folder to write")->required();
  a.option("--imgsz", o.imgsz, "image size (square)");
  a.option("--supersample", o.supersample, "rays per pixel side (2 = 2x2)");
  a.option("--workers", o.workers, "render threads (0: cores + 1)");
  a.option("--format", r.format, "png | jpg (default: png; jpg with --sequence)");
  a.flag("--quiet", quiet, "no progress bar");
  a.flag("--overwrite", o.overwrite, "replace the dataset (or sequence) in a non-empty --out");
  a.option("--n", o.n, "images")->group(kStill);
  a.option("--perturb", o.perturb, "scale of the per-image rig variation (0: none)")->group(kStill);
  a.option("--height-range", r.height_range, "LO,HI: camera height uniform in [LO, HI] m")->group(kStill);
  a.option("--tilt-deg", o.tilt_deg, "pitch and roll ~ N(0, SD degrees) (-1: the preset's)")->group(kStill);
  a.option("--pp-shift", o.pp_shift_px, "principal point offset uniform in +-PX at 512 px (-1: the preset's)")
      ->group(kStill);
  a.option("--lens", o.lens, "equidistant | equisolid | stereographic (default: the preset's)")->group(kStill);
  a.flag("--sequence", r.is_sequence, "a video sequence with track ids in MOTChallenge layout")->group(kSequence);
  a.option("--frames", so.frames, "frames of the sequence")->group(kSequence);
  a.option("--fps", so.fps, "frames per second (time step 1/fps)")->group(kSequence);
  a.option("--camera-motion", so.camera_motion, "boat: scale of the camera's roll/pitch/heave (0: steady water)")
      ->group(kSequence);
  a.parse();
  o.progress = !quiet;
  reject_extra_words(a);
  if (r.is_sequence)
    a.reject_group(kStill, "is a flag of still datasets, not of --sequence");
  else
    a.reject_group(kSequence, "goes with --sequence");
  std::printf("%s\n", omnidist::engine::run_synth(r).c_str());
  return 0;
}

const char* const kMore = R"(
  --sequence renders a video sequence instead (--frames N at --fps F) in
  MOTChallenge layout: seqinfo.ini, img1/, gt/gt.txt (frame,id,x,y,w,h,1,class,
  visibility,distance,range_rate), gt/camera.txt, calibration.yaml.

  Rig range (generalization study): each option replaces the preset's per-image
  draw; --height-range also sets calibration.yaml's nominal height to its midpoint,
  --lens the calibrated lens (same image circle and field of view).
)";
}  // namespace

OD_COMMAND(synth, "render a synthetic 360-degree fisheye dataset or sequence (--preset loaf|ulm|boat)", kMore,
           run_synth);
