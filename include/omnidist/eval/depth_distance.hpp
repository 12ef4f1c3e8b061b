#pragma once
// Depth-model distance estimator (the paper's Y7-DA2): a network maps the
// image to a dense map; a box's distance is the mean of its n lowest depths.
// The network is Depth-Anything-V2 built natively (model/depth_anything.hpp,
// `arch` + `weights`), or any TorchScript file (`path`). Options come from
// `eval.depth_model`:
//
//   eval:
//     depth_model:
//       arch: vits                    # native Depth-Anything-V2: vits | vitb | vitl | vitg
//       weights: models/depth_anything_v2_vits.pth   # the official state dict
//       input_size: 518               # native: the shorter side, as the official infer_image
//       # path: models/da2.pt         # or: a TorchScript file (then input_size: [width, height])
//       mean: [0.485, 0.456, 0.406]   # RGB normalisation of x/255
//       std: [0.229, 0.224, 0.225]
//       output: disparity             # metric (metres) | disparity (relative, larger = nearer)
//       max_depth: 20                 # native metric model: sigmoid · max_depth (official 20 indoor, 80 outdoor)
//       n_lowest: 20                  # depths averaged per box
//       fit_split: val                # disparity: split whose ground truth fits scale/shift
//       fit_images: 50                # at most this many images of it (0 = all)
//       scale: null                   # disparity: fixed 1/d = scale·disp + shift (skips the fit)
//       shift: null
//
// The native model runs as the official `infer_image`: BGR → RGB, /255, a
// bicubic resize keeping the aspect ratio so that the shorter side is at
// least input_size and both are multiples of 14 (depth_anything_input_size),
// ImageNet normalisation; its map is resized back bilinearly with aligned
// corners. It runs on the run's `device` in its inference `precision`
// (bf16 where chosen). TorchScript output shapes accepted: [1, 1, h, w],
// [1, h, w] or [h, w] (any h, w; resized bilinearly to the image). Anything
// else is refused naming the input and output shapes. For `disparity` the
// box statistic is the mean of the n largest disparities (the n lowest
// depths) and the distance is 1 / (scale·disp + shift), scale and shift
// fitted by least squares on the fit split's ground-truth boxes against 1/d.
// Estimates are clipped to [0, d_max]; a non-positive 1/d gives d_max.
// The header is torch-free (pimpl).
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "omnidist/eval/distance_estimator.hpp"

namespace YAML {
class Node;
}

namespace omnidist::eval {

struct DepthModelOptions {
  std::string path;     ///< TorchScript file ("" with `arch`)
  std::string arch;     ///< native Depth-Anything-V2 size ("" with `path`)
  std::string weights;  ///< native: the state dict
  int input_size = 518;                ///< native: the shorter side's minimum (a multiple of 14 is taken)
  int input_w = 518, input_h = 518;    ///< TorchScript: the network's input
  double max_depth = 20;               ///< native metric model
  double mean[3] = {0.485, 0.456, 0.406};
  double stdev[3] = {0.229, 0.224, 0.225};  ///< key `std`
  std::string output = "disparity";  ///< metric | disparity
  int n_lowest = 20;
  std::string fit_split = "val";
  int fit_images = 50;
  std::optional<double> scale, shift;
  /// Where and how the native model runs: the run's `device` and inference
  /// `precision` (not keys of eval.depth_model; make_distance_estimator sets them).
  std::string device = "cpu", precision = "fp32";
  bool native() const { return !arch.empty(); }
  /// From the `eval.depth_model` map; ConfigError naming `eval.depth_model.<key>`.
  static DepthModelOptions from_yaml(const YAML::Node& node);
};

/// The official Depth-Anything-V2 input size for a width × height image
/// (transform.Resize with keep_aspect_ratio, lower_bound, multiple of 14):
/// both sides scaled by max(input_size/height, input_size/width), each
/// rounded to a multiple of 14 (half to even), taken up to the next one when
/// that falls below input_size. Returns {width, height}.
std::pair<int, int> depth_anything_input_size(int width, int height, int input_size = 518);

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
  cv::Mat predict_native(const cv::Mat& bgr);
  struct Net;
  std::unique_ptr<Net> net_;
  DepthModelOptions opt_;
  double d_max_;
};

}  // namespace omnidist::eval
