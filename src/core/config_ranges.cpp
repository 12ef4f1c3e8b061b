#include "omnidist/core/config_ranges.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <sstream>

#include "omnidist/core/config.hpp"

namespace omnidist {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
// {key, lo, hi, lo_open, hi_open, integer}
ConfigRange open_lo(const char* k, double lo, double hi = kInf) { return {k, lo, hi, true, false, false}; }
ConfigRange closed(const char* k, double lo, double hi = kInf) { return {k, lo, hi, false, false, false}; }
ConfigRange whole(const char* k, double lo, double hi = kInf) { return {k, lo, hi, false, false, true}; }
ConfigRange half_open(const char* k, double lo, double hi) { return {k, lo, hi, false, true, false}; }

std::string range_text(const ConfigRange& r) {
  std::ostringstream os;
  os << (r.integer ? "a whole number " : "a number ");
  if (std::isinf(r.hi)) {
    os << (r.lo_open ? "> " : ">= ") << r.lo;
  } else {
    os << "in " << (r.lo_open ? "(" : "[") << r.lo << ", " << r.hi << (r.hi_open ? ")" : "]");
  }
  return os.str();
}

bool in_range(const ConfigRange& r, double v) {
  return std::isfinite(v) && (r.lo_open ? v > r.lo : v >= r.lo) && (r.hi_open ? v < r.hi : v <= r.hi) &&
         (!r.integer || v == std::floor(v));
}

[[noreturn]] void refuse(const ConfigRange& r, const std::string& value) {
  throw ConfigError(r.key, "must be " + range_text(r) + ", got " + value);
}
}  // namespace

const std::vector<ConfigRange>& config_ranges() {
  static const std::vector<ConfigRange> t = {
      whole("seed", 0), whole("threads", 0), whole("precision_fp32_stem", 0),
      whole("data.imgsz", 32), whole("data.workers", 0), whole("data.prefetch", 1), whole("data.max_images", 0),
      whole("model.nc", 0, 10000), whole("model.weights_nc", -1, 10000), closed("model.d_max", 0), open_lo("model.h_max", 0), open_lo("model.prior_log_range", 0),
      open_lo("hyp.lr0", 0), open_lo("hyp.lrf", 0), half_open("hyp.momentum", 0, 1), closed("hyp.weight_decay", 0),
      closed("hyp.warmup_epochs", 0), whole("hyp.warmup_min_iters", 0), closed("hyp.warmup_momentum", 0, 1),
      closed("hyp.warmup_bias_lr", 0), closed("hyp.box", 0), closed("hyp.cls", 0), closed("hyp.obj", 0),
      closed("hyp.dist", 0), closed("hyp.height", 0), closed("hyp.dist_nll_beta", 0, 1),
      // -1 = off; a fraction of 1 would leave no weight for the other terms.
      half_open("hyp.dist_fraction", -1, 1), half_open("hyp.height_fraction", -1, 1),
      open_lo("hyp.cls_pw", 0), open_lo("hyp.obj_pw", 0), closed("hyp.iou_t", 0, 1), open_lo("hyp.anchor_t", 0),
      closed("hyp.gr", 0, 1), closed("hyp.fl_gamma", 0), half_open("hyp.label_smoothing", 0, 1),
      whole("hyp.loss_ota", 0, 1), closed("hyp.hsv_h", 0, 1), closed("hyp.hsv_s", 0, 1), closed("hyp.hsv_v", 0, 1),
      closed("hyp.rotate", 0, 180), closed("hyp.degrees", 0, 180), closed("hyp.translate", 0, 1),
      half_open("hyp.scale", 0, 1), half_open("hyp.shear", 0, 90), closed("hyp.perspective", 0, 0.01),
      closed("hyp.flipud", 0, 1), closed("hyp.fliplr", 0, 1), closed("hyp.mosaic", 0, 1), closed("hyp.roll", 0, 1),
      whole("train.epochs", 1), whole("train.batch", 1), whole("train.nbs", 1), closed("train.ema_decay", 0, 1),
      open_lo("train.ema_tau", 0), closed("train.grad_clip", 0), whole("train.patience", 0),
      whole("train.val_interval", 1), closed("train.fitness_dist_weight", 0), whole("train.max_bad_steps", 0),
      whole("train.max_iters", 0), whole("train.save_period", 0),
      // NMS keeps a score > conf: a conf of 1 would keep nothing. It drops a box whose IoU with a kept one
      // is > iou: 1 suppresses nothing, 0 every overlap; both are usable settings.
      half_open("eval.conf", 0, 1), closed("eval.iou", 0, 1), whole("eval.max_det", 1),
      // A pair needs IoU > match_iou: 0 pairs any overlap, 1 would pair nothing.
      half_open("eval.match_iou", 0, 1), ConfigRange{"eval.interval_level", 0, 1, true, true, false}, whole("eval.batch", 1), whole("eval.shift_pp", -1e9, 1e9),
      half_open("detect.conf", 0, 1), closed("detect.iou", 0, 1), whole("detect.max_det", 1),
      half_open("track.high_thresh", 0, 1), half_open("track.low_thresh", 0, 1), closed("track.new_track_thresh", -1, 1),
      closed("track.match_thresh", 0, 1), whole("track.buffer", 0), closed("track.range_sigma", 0),
      closed("track.range_sigma_rel", 0), open_lo("track.range_accel", 0), open_lo("track.range_velocity_sigma", 0),
      closed("track.fps", 0), closed("track.min_box_area", 0),
      open_lo("track.ground_accel", 0), open_lo("track.ground_velocity_sigma", 0), closed("track.azimuth_sigma", 0),
      closed("track.azimuth_sigma_box", 0), closed("track.gate", 0), whole("track.gate_reset", 0),
      open_lo("track.foot_sigma_box", 0), closed("track.foot_sigma_rel", 0),
      whole("quant.calib_images", 1), whole("quant.fp32_stem", 0), ConfigRange{"quant.percentile", 0, 100, true, false, false},
      whole("distributed.nproc", 1), whole("distributed.timeout_s", 1),
  };
  return t;
}

void check_config_ranges(const Config& c) {
  for (const auto& r : config_ranges()) {
    YAML::Node n = c.node(r.key);
    if (!n || n.IsNull()) continue;  // absent keys are reported where they are read
    double v = 0;
    bool ok = n.IsScalar();
    if (ok) {
      // YAML spells infinity/NaN .inf/.nan; strtod also takes inf/nan: both are refused below.
      const std::string& s = n.Scalar();
      char* end = nullptr;
      v = std::strtod(s.c_str(), &end);
      ok = !s.empty() && end && *end == '\0';
      if (!ok) {
        try {
          v = n.as<double>();
          ok = true;
        } catch (const YAML::Exception&) {
        }
      }
    }
    if (!ok || !in_range(r, v)) refuse(r, YAML::Dump(n));
  }
  // The run folder is <project>/<name>: an empty name would make runs/2,
  // runs/3 ... and a '/' a nested folder that resume cannot find by name.
  if (YAML::Node n = c.node("name"); n.IsDefined() && (n.IsNull() || n.IsScalar())) {
    const std::string s = n.IsNull() ? "" : n.Scalar();
    if (s.empty() || s == "." || s == ".." || s.find('/') != std::string::npos)
      throw ConfigError("name", "must be a folder name (not empty, no '/'), got '" + s + "'");
  }
}

void check_range(const std::string& key, double value) {
  for (const auto& r : config_ranges()) {
    if (key != r.key) continue;
    if (!in_range(r, value)) refuse(r, fmt::format("{}", value));
    return;
  }
  throw Error("check_range: no range for config key '" + key + "'");
}

}  // namespace omnidist
