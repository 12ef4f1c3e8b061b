#include "omnidist/engine/synth_command.hpp"

#include <fmt/printf.h>

#include "omnidist/core/error.hpp"

namespace omnidist::engine {

namespace {

// "2,5" → {2, 5}.
std::vector<double> parse_range(const std::string& v) {
  auto c = v.find(',');
  if (c == std::string::npos) throw Error("synth: --height-range wants LO,HI, got '" + v + "'");
  return {std::stod(v.substr(0, c)), std::stod(v.substr(c + 1))};
}

std::string render_sequence(const data::SynthOptions& o, data::SynthSequenceOptions so,
                            const std::optional<std::string>& format) {
  so.preset = o.preset;
  so.seed = o.seed;
  so.imgsz = o.imgsz;
  so.supersample = o.supersample;
  so.workers = o.workers;
  so.ext = format.value_or("jpg");
  so.progress = o.progress;
  so.overwrite = o.overwrite;
  auto s = data::write_synth_sequence(so, o.out);
  return fmt::sprintf("%d frames, %zu tracks, %d boxes, %.1f s, %.2f frames/s -> %s", s.frames,
                      s.track_objects.size(), s.rows, s.seconds, s.frames_per_s, o.out);
}

}  // namespace

std::string run_synth(const SynthRequest& r) {
  if (r.is_sequence) return render_sequence(r.still, r.sequence, r.format);
  data::SynthOptions o = r.still;
  if (r.height_range) o.height_range = parse_range(*r.height_range);
  o.ext = r.format.value_or("png");
  auto s = data::generate_synth_dataset(o);
  return fmt::sprintf("%d images, %d objects, %.1f s, %.2f images/s -> %s", s.images, s.objects, s.seconds,
                      s.images_per_s, o.out);
}

}  // namespace omnidist::engine
