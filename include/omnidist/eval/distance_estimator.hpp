#pragma once
// Distance estimators behind one interface: image + detections → distances
// (docs/metrics.md "Distance estimators"). Any estimator can be evaluated on
// any detector's boxes:
//   learned      the detector's own distance head (values left as they are)
//   geometric    calibration.yaml + foot-point rule + nominal camera height (Y7-Geo)
//   depth-model  a TorchScript monocular depth network (Y7-DA2), eval/depth_distance.hpp
// This header is torch-free.
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "omnidist/eval/detection.hpp"
#include "omnidist/geometry/calibration.hpp"

namespace omnidist {
class Config;
}
namespace omnidist::data {
class Dataset;
}

namespace omnidist::eval {

class DistanceEstimator {
 public:
  virtual ~DistanceEstimator() = default;
  virtual std::string name() const = 0;
  /// Whether estimate() needs the pixels (else an empty Mat is passed).
  virtual bool needs_image() const { return false; }
  /// Set `dets[i].distance` (metres) for every detection. `image`: the
  /// original-size BGR image the boxes are in (empty unless needs_image());
  /// `size`: its size.
  virtual void estimate(const cv::Mat& image, cv::Size size, std::vector<Detection>& dets) = 0;
};

/// The head's values, unchanged.
class LearnedDistance : public DistanceEstimator {
 public:
  std::string name() const override { return "learned"; }
  void estimate(const cv::Mat&, cv::Size, std::vector<Detection>&) override {}
};

/// The paper's geometric baseline (Y7-Geo): the foot point (the box point
/// nearest the principal point, geometry/foot_point.hpp) is cast through the
/// calibrated lens of a camera at the NOMINAL height and pose of
/// calibration.yaml; its ground distance is the estimate. The calibration is
/// rescaled to each image size. A foot ray that misses the ground (θ ≥ 90°)
/// gives d_max; estimates are clipped to [0, d_max] (d_max > 0).
class GeometricDistance : public DistanceEstimator {
 public:
  GeometricDistance(geometry::Calibration calib, double d_max);
  std::string name() const override { return "geometric"; }
  void estimate(const cv::Mat& image, cv::Size size, std::vector<Detection>& dets) override;
  double estimate_box(const Detection& d, cv::Size size);

 private:
  const geometry::Camera& camera_for(cv::Size size);
  geometry::Calibration calib_;
  double d_max_;
  cv::Size cam_size_;
  geometry::Camera cam_;
};

/// Where evaluated distances come from (eval.distance, --distance).
enum class DistanceSource { kLearned, kGeometric, kDepthModel };

/// What an estimator is made from. `ds`: the dataset evaluated (its
/// calibration for geometric; its root for a depth model's fit split); `cfg`:
/// the run's config (eval.depth_model options); `device`, `precision`: the
/// run's (engine/run_inputs.hpp), where a network estimator runs.
struct EstimatorInputs {
  const Config& cfg;
  const data::Dataset& ds;
  double d_max;
  std::string device = "cpu", precision = "fp32";
};

/// The registry of distance sources, one row each: eval.distance's name and
/// the estimator's factory (ConfigError naming eval.distance when the inputs
/// do not allow it, e.g. a dataset without calibration). To add a source: its
/// DistanceSource value, its row in distance_sources()
/// (src/eval/distance_estimator.cpp) and its class beside GeometricDistance.
struct DistanceSourceEntry {
  DistanceSource source;
  const char* name;
  std::unique_ptr<DistanceEstimator> (*make)(const EstimatorInputs&);
};
const std::vector<DistanceSourceEntry>& distance_sources();
/// eval.distance's value → its source; ConfigError naming `key` and the
/// choices for an unknown one.
DistanceSource parse_distance_source(const std::string& name, const std::string& key = "eval.distance");
std::string to_string(DistanceSource s);

/// The estimator of `source` (the learned head: LearnedDistance, which
/// leaves the values as they are).
std::unique_ptr<DistanceEstimator> make_distance_estimator(DistanceSource source, const EstimatorInputs& in);

}  // namespace omnidist::eval
