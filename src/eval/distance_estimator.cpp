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

namespace {

std::unique_ptr<DistanceEstimator> make_learned(const EstimatorInputs&) { return std::make_unique<LearnedDistance>(); }

std::unique_ptr<DistanceEstimator> make_geometric(const EstimatorInputs& in) {
  const auto& dc = in.ds.config();
  if (dc.equirect())
    throw ConfigError("eval.distance", "geometric works on fisheye boxes; dataset " + dc.root +
                                           " is equirectangular (evaluate the fisheye dataset instead)");
  const std::string path = dc.calibration_path();
  if (path.empty())
    throw ConfigError("eval.distance", "geometric needs a calibration file; dataset " + dc.root + " has no `calibration:`");
  return std::make_unique<GeometricDistance>(geometry::read_calibration(path), in.d_max);
}

std::unique_ptr<DistanceEstimator> make_depth_model(const EstimatorInputs& in) {
  auto opt = DepthModelOptions::from_yaml(in.cfg.node("eval.depth_model"));
  opt.device = in.device;
  opt.precision = in.precision;
  auto est = std::make_unique<DepthModelDistance>(opt, in.d_max);
  if (opt.output == "disparity" && !est->fitted()) {
    data::Dataset fit_ds(in.ds.config(), opt.fit_split);
    const int n = est->fit(fit_ds);
    spdlog::info("depth model: 1/d = {:.6g}·disparity + {:.6g} fitted on {} boxes of split '{}'", est->scale(),
                 est->shift(), n, opt.fit_split);
  }
  return est;
}

}  // namespace

const std::vector<DistanceSourceEntry>& distance_sources() {
  static const std::vector<DistanceSourceEntry> t = {
      {DistanceSource::kLearned, "learned", make_learned},
      {DistanceSource::kGeometric, "geometric", make_geometric},
      {DistanceSource::kDepthModel, "depth-model", make_depth_model},
  };
  return t;
}

DistanceSource parse_distance_source(const std::string& name, const std::string& key) {
  std::string choices;
  const auto& t = distance_sources();
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (name == t[i].name) return t[i].source;
    choices += (i == 0 ? "" : i + 1 == t.size() ? " or " : ", ") + std::string(t[i].name);
  }
  throw ConfigError(key, "must be " + choices + ", not '" + name + "'");
}

std::string to_string(DistanceSource s) {
  for (const auto& e : distance_sources())
    if (e.source == s) return e.name;
  throw Error("distance source " + std::to_string(int(s)) + " has no row in distance_sources()");
}

std::unique_ptr<DistanceEstimator> make_distance_estimator(DistanceSource source, const EstimatorInputs& in) {
  for (const auto& e : distance_sources())
    if (e.source == source) return e.make(in);
  throw Error("distance source " + std::to_string(int(source)) + " has no row in distance_sources()");
}

}  // namespace omnidist::eval
