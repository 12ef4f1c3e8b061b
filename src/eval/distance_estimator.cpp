#include "omnidist/eval/distance_estimator.hpp"

#include <algorithm>
#include <cmath>
#include <spdlog/spdlog.h>

#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/eval/depth_distance.hpp"
#include "omnidist/geometry/foot_point.hpp"

namespace omnidist::eval {

GeometricDistance::GeometricDistance(geometry::Calibration calib, double d_max)
    : calib_(std::move(calib)), d_max_(d_max) {}

const geometry::Camera& GeometricDistance::camera_for(cv::Size size) {
  if (size != cam_size_) {
    const geometry::Calibration c =
        size.width == calib_.width && size.height == calib_.height ? calib_ : calib_.scaled(size.width, size.height);
    cam_ = c.camera();  // nominal height and pose: all the baseline may know
    cam_size_ = size;
  }
  return cam_;
}

double GeometricDistance::estimate_box(const Detection& d, cv::Size size) {
  const auto& cam = camera_for(size);
  const auto g = geometry::foot_point_distance(geometry::PixelBox{d.x1, d.y1, d.x2, d.y2}, cam);
  double v = g && std::isfinite(*g) ? *g : (d_max_ > 0 ? d_max_ : std::numeric_limits<double>::infinity());
  if (d_max_ > 0) v = std::clamp(v, 0.0, d_max_);
  return v;
}

void GeometricDistance::estimate(const cv::Mat&, cv::Size size, std::vector<Detection>& dets) {
  for (auto& d : dets) d.distance = static_cast<float>(estimate_box(d, size));
}

std::unique_ptr<DistanceEstimator> make_distance_estimator(const std::string& kind, const Config& cfg,
                                                           const data::Dataset& ds, double d_max) {
  if (kind == "learned") return std::make_unique<LearnedDistance>();
  if (kind == "geometric") {
    if (ds.config().equirect())
      throw ConfigError("eval.distance", "geometric works on fisheye boxes; dataset " + ds.config().root +
                                             " is equirectangular (evaluate the fisheye dataset instead)");
    const std::string path = ds.config().calibration_path();
    if (path.empty())
      throw ConfigError("eval.distance", "geometric needs a calibration file; dataset " + ds.config().root +
                                             " has no `calibration:`");
    return std::make_unique<GeometricDistance>(geometry::read_calibration(path), d_max);
  }
  if (kind == "depth-model") {
    auto opt = DepthModelOptions::from_yaml(cfg.node("eval.depth_model"));
    opt.device = cfg.get<std::string>("device");
    opt.precision = cfg.get<std::string>("precision");
    auto est = std::make_unique<DepthModelDistance>(opt, d_max);
    if (opt.output == "disparity" && !est->fitted()) {
      data::Dataset fit_ds(ds.config(), opt.fit_split);
      const int n = est->fit(fit_ds);
      spdlog::info("depth model: 1/d = {:.6g}·disparity + {:.6g} fitted on {} boxes of split '{}'", est->scale(),
                   est->shift(), n, opt.fit_split);
    }
    return est;
  }
  throw ConfigError("eval.distance", "unknown estimator '" + kind + "' (learned | geometric | depth-model)");
}

}  // namespace omnidist::eval
