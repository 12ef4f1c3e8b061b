#include "omnidist/loss/loss_weights.hpp"

#include <fmt/format.h>

#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"

namespace omnidist::loss {

double LossWeights::total(bool cls_active, bool dist_active, bool height_active) const {
  return box + obj + (cls_active ? cls : 0.0) + (dist_active ? dist : 0.0) + (height_active ? height : 0.0);
}

LossWeights resolve_weights(const WeightInputs& in) {
  LossWeights w;
  const double level = 3.0 / in.nl;
  w.box = in.box * level;
  w.cls = in.cls * in.nc / 80.0 * level;
  w.obj = in.obj * (in.imgsz / 640.0) * (in.imgsz / 640.0) * level;
  w.dist = in.distance ? in.dist : 0.0;
  w.height = in.camera_height ? in.height : 0.0;
  const bool use_df = in.distance && in.dist_fraction >= 0;
  const bool use_hf = in.camera_height && in.height_fraction >= 0;
  if (use_df || use_hf) {
    const double fd = use_df ? in.dist_fraction : 0.0;
    const double fh = use_hf ? in.height_fraction : 0.0;
    // Each fraction's own range is the config's (core/config_ranges); their sum is not a one-key range.
    if (fd + fh >= 1.0)
      throw ConfigError("hyp.dist_fraction", fmt::format("hyp.dist_fraction + hyp.height_fraction must be < 1 (the "
                                                         "detector terms keep the rest), got {} + {}", fd, fh));
    const bool cls_active = in.nc > 1;
    const double s = w.box + w.obj + (cls_active ? w.cls : 0.0);
    const double keep = 1.0 - fd - fh;
    w.box *= keep;
    w.obj *= keep;
    w.cls *= keep;
    if (use_df) w.dist = fd * s;
    if (use_hf) w.height = fh * s;
    // Absolute gains stay for a term that has no fraction.
  }
  return w;
}

WeightInputs WeightInputs::from_config(const Config& cfg) {
  WeightInputs in;
  in.box = cfg.get<double>("hyp.box");
  in.obj = cfg.get<double>("hyp.obj");
  in.cls = cfg.get<double>("hyp.cls");
  in.dist = cfg.get<double>("hyp.dist");
  in.height = cfg.get<double>("hyp.height");
  in.dist_fraction = cfg.get<double>("hyp.dist_fraction");
  in.height_fraction = cfg.get<double>("hyp.height_fraction");
  return in;
}

}  // namespace omnidist::loss
