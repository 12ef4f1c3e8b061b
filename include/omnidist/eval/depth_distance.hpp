#pragma once
// Depth-model distance estimator (the paper's Y7-DA2): a TorchScript network
// (torch::jit::load) maps the image to a dense map; a box's distance is the
// mean of its n lowest depths. Options come from `eval.depth_model`:
//
//   eval:
//     depth_model:
//       path: models/depth_anything_v2_small.pt   # TorchScript file (required)
//       input_size: [518, 518]        # width, height fed to the network
//       mean: [0.485, 0.456, 0.406]   # RGB normalisation of x/255
//       std: [0.229, 0.224, 0.225]
//       output: disparity             # metric (metres) | disparity (relative, larger = nearer)
//       n_lowest: 20                  # depths averaged per box
//       fit_split: val                # disparity: split whose ground truth fits scale/shift
//       fit_images: 50                # at most this many images of it (0 = all)
//       scale: null                   # disparity: fixed 1/d = scale·disp + shift (skips the fit)
//       shift: null
//
// Output shapes accepted: [1, 1, h, w], [1, h, w] or [h, w] (any h, w;
// resized bilinearly to the image). Anything else is refused naming the
// input and output shapes. For `disparity` the box statistic is the mean of
// the n largest disparities (the n lowest depths) and the distance is
// 1 / (scale·disp + shift), scale and shift fitted by least squares on the
// fit split's ground-truth boxes against 1/d. Estimates are clipped to
// [0, d_max]; a non-positive 1/d gives d_max.
// The header is torch-free (pimpl); the .cpp uses torch/script.h.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "omnidist/eval/distance_estimator.hpp"

namespace YAML {
class Node;
}

namespace omnidist::eval {

struct DepthModelOptions {
  std::string path;
  int input_w = 518, input_h = 518;
  double mean[3] = {0.485, 0.456, 0.406};
  double stdev[3] = {0.229, 0.224, 0.225};  ///< key `std`
  std::string output = "disparity";  ///< metric | disparity
  int n_lowest = 20;
  std::string fit_split = "val";
  int fit_images = 50;
  std::optional<double> scale, shift;
  /// From the `eval.depth_model` map; ConfigError naming `eval.depth_model.<key>`.
  static DepthModelOptions from_yaml(const YAML::Node& node);
};

/// One image with ground truth, for the disparity fit.
struct DepthFitSample {
  cv::Mat image;  ///< BGR, original size
  std::vector<GroundTruth> truths;
};

class DepthModelDistance : public DistanceEstimator {
 public:
  DepthModelDistance(DepthModelOptions opt, double d_max);
  ~DepthModelDistance() override;
  std::string name() const override { return "depth-model"; }
  bool needs_image() const override { return true; }
  void estimate(const cv::Mat& image, cv::Size size, std::vector<Detection>& dets) override;

  /// The network's map resized to the image (CV_32F): depth or disparity.
  cv::Mat predict_map(const cv::Mat& bgr);
  /// The box statistic on a map: mean of the n lowest depths (metric) or of
  /// the n largest disparities (disparity).
  double box_statistic(const cv::Mat& map, float x1, float y1, float x2, float y2) const;
  /// Fit 1/d = scale·disp + shift (disparity output); returns the number of
  /// boxes used. Error when fewer than 2 usable boxes or no spread.
  int fit(const std::vector<DepthFitSample>& samples);
  /// The same on the first `fit_images` images of a dataset split.
  int fit(const data::Dataset& ds);
  bool fitted() const { return opt_.scale.has_value() && opt_.shift.has_value(); }
  double scale() const { return opt_.scale.value_or(0); }
  double shift() const { return opt_.shift.value_or(0); }
  const DepthModelOptions& options() const { return opt_; }

 private:
  double to_distance(double stat) const;
  struct Net;
  std::unique_ptr<Net> net_;
  DepthModelOptions opt_;
  double d_max_;
};

}  // namespace omnidist::eval
