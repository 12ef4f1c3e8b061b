#pragma once
// A detector loaded from a checkpoint (.ckpt) or an exported ONNX file: BGR
// images in, objects with their distance out. The same loading, settings and
// results as `omnidist detect` (docs/api.md).
//
//   omnidist::DetectorOptions o;
//   o.conf = 0.3;
//   omnidist::Detector det("runs/quickstart/best.ckpt", o);
//   for (const omnidist::Object& obj : det.detect(cv::imread("frame.jpg")))
//     std::cout << obj.name << " " << obj.score << " " << obj.distance.value_or(-1) << " m\n";
#include <memory>
#include <optional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "omnidist/api/objects.hpp"

namespace omnidist {

/// How to load and run a model. Unset fields keep the checkpoint's own
/// settings (its config's detect.* keys, as `omnidist detect` does).
struct DetectorOptions {
  std::string device;  ///< "" = the checkpoint's `device` (auto: CUDA when present); cpu | cuda | cuda:N
  /// "" = the checkpoint's `precision`; auto | fp32 | bf16 | fp16 | int8
  /// (int8: a checkpoint from `omnidist quantize`).
  std::string precision;
  std::optional<double> conf;   ///< confidence threshold (detect.conf)
  std::optional<double> iou;    ///< NMS IoU threshold (detect.iou)
  std::optional<int> max_det;   ///< at most this many objects per image (detect.max_det)
  /// "" = the learned head; geometric | depth-model (eval.distance: these
  /// need `data` for the calibration).
  std::string distance;
  std::string data;   ///< DATASET.yaml: class names and calibration ("" = the checkpoint's dataset)
  bool fuse = true;   ///< fuse Conv+BN for inference (detect.fuse)
  /// Any other config key as `key=value` (configs/default.yaml lists them);
  /// applied after the fields above.
  std::vector<std::string> overrides;
};

class Detector {
 public:
  /// Loads `weights` (.ckpt or .onnx); std::runtime_error naming the file,
  /// key or value that is wrong.
  explicit Detector(const std::string& weights, const DetectorOptions& options = {});
  ~Detector();
  Detector(Detector&&) noexcept;
  Detector& operator=(Detector&&) noexcept;
  Detector(const Detector&) = delete;
  Detector& operator=(const Detector&) = delete;

  /// Objects of one BGR uint8 image (CV_8UC3), in its pixels, by decreasing score.
  std::vector<Object> detect(const cv::Mat& bgr);
  /// Each image of a batch, in order (the same objects as one by one).
  std::vector<std::vector<Object>> detect(const std::vector<cv::Mat>& bgr);
  /// The image with boxes and "name score d m" labels drawn (the overlay of `omnidist detect`).
  cv::Mat draw(const cv::Mat& bgr, const std::vector<Object>& objects) const;

  /// Class names, by class index.
  const std::vector<std::string>& names() const;
  /// The resolved settings as YAML (the checkpoint's config with the options applied).
  std::string config_yaml() const;

 private:
  friend class Tracker;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace omnidist
