#include "omnidist/model/yolo_config.hpp"

#include "omnidist/core/config.hpp"

namespace omnidist::model {

YoloOptions yolo_options_from_config(const Config& cfg, int nc, double d_max) {
  return YoloOptions(cfg.get<std::string>("model.cfg"))
      .nc(nc)
      .distance(cfg.get<bool>("model.distance"))
      .camera_height(cfg.get<bool>("model.camera_height"))
      .d_max(d_max)
      .dist_norm(cfg.get<std::string>("model.dist_norm"))
      .h_max(cfg.get<double>("model.h_max"))
      .distance_head(cfg.get<std::string>("model.distance_head"))
      .prior_log_range(cfg.get<double>("model.prior_log_range"))
      .prior_height(cfg.get<std::string>("model.prior_height"))
      .prior_polar(cfg.get<bool>("model.prior_polar"))
      .distance_uncertainty(cfg.get<std::string>("model.distance_uncertainty"));
}

}  // namespace omnidist::model
