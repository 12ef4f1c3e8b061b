#include "omnidist/model/yolo_config.hpp"

#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"

namespace omnidist::model {

namespace {
/// A string key parsed by `parse`, the error naming the key.
template <class Parse>
auto parsed_key(const Config& cfg, const std::string& key, Parse parse) {
  const auto v = cfg.get<std::string>(key);
  try {
    return parse(v);
  } catch (const Error& e) {
    throw ConfigError(key, e.what());
  }
}
}  // namespace

YoloOptions yolo_options_from_config(const Config& cfg, int nc, double d_max) {
  YoloOptions o(cfg.get<std::string>("model.cfg"));
  o.nc(nc).distance(cfg.get<bool>("model.distance")).camera_height(cfg.get<bool>("model.camera_height"));
  o.distance_head()
      .d_max(d_max)
      .norm(parsed_key(cfg, "model.dist_norm", parse_distance_norm))
      .kind(parsed_key(cfg, "model.distance_head", parse_distance_head_kind))
      .prior_log_range(cfg.get<double>("model.prior_log_range"))
      .prior_height(parsed_key(cfg, "model.prior_height", parse_prior_height))
      .prior_polar(cfg.get<bool>("model.prior_polar"))
      .uncertainty(parsed_key(cfg, "model.distance_uncertainty", parse_distance_uncertainty));
  o.height_head().h_max(cfg.get<double>("model.h_max"));
  return o;
}

}  // namespace omnidist::model
