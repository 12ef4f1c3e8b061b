#pragma once
// Inference on images, folders and videos: letterbox → model → NMS (detect.*
// settings) → boxes in original pixels → distances from an estimator; writes
// overlays (box, class, score, metres) and detections.jsonl (the predictions
// file format, so `omnidist eval --predictions` can score it).
//
//   auto lm = load_model_checkpoint("best.ckpt", torch::kCPU, /*fuse=*/true);
//   Predictor p(lm.model, PredictOptions::from_config(lm.cfg), names);
//   auto dets = p.predict(cv::imread("x.jpg"));
//   detect_source(p, "video.mp4", "runs/detect");
#include <torch/torch.h>

#include <functional>
#include <optional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "omnidist/core/config.hpp"
#include "omnidist/eval/detection.hpp"
#include "omnidist/eval/distance_estimator.hpp"
#include "omnidist/eval/distance_interval.hpp"
#include "omnidist/model/device_precision.hpp"
#include "omnidist/model/yolo.hpp"

namespace omnidist::engine {

struct PredictOptions {
  double conf = 0.25, iou = 0.45;
  int max_det = 300;
  int imgsz = 512;
  bool multi_label = false;
  /// "" = run the model as given (load_model_checkpoint already applied the
  /// config's `precision`); auto | fp32 | bf16 | fp16 = cast the (shared)
  /// model's weights to it for inference (Yolo::set_compute_dtype).
  std::string precision;
  /// With a low `precision`: leading layers kept fp32 (precision_fp32_stem).
  int fp32_stem = model::kDefaultFp32StemLayers;
  /// detect.conf, detect.iou, detect.max_det, data.imgsz and precision_fp32_stem.
  static PredictOptions from_config(const Config& cfg);
  /// ConfigError for conf, iou or max_det outside its detect.* key's range
  /// (core/config_ranges); the Predictor calls it.
  void check_ranges() const;
};

/// A model other than ours (e.g. an ONNX file through OpenCV DNN): images
/// [1, 3, H, W] in [0, 1] → decoded [1, A, layout.no()], at a fixed size.
struct DecodedBackend {
  std::function<torch::Tensor(const torch::Tensor&)> forward;
  model::AnchorLayout layout;
  int height = 640, width = 640;  ///< the input size it takes
};

class Predictor {
 public:
  Predictor(DecodedBackend backend, PredictOptions opt, std::vector<std::string> names,
            eval::DistanceEstimator* estimator = nullptr);
  /// `estimator` (not owned; null = the learned head) fills the distances.
  Predictor(model::Yolo model, PredictOptions opt, std::vector<std::string> names,
            torch::Device device = torch::kCPU, eval::DistanceEstimator* estimator = nullptr);
  /// Detections of one BGR image, in its pixels, by decreasing score.
  std::vector<eval::Detection> predict(const cv::Mat& bgr);
  /// The image with boxes and "name score d m" labels drawn.
  cv::Mat draw(const cv::Mat& bgr, const std::vector<eval::Detection>& dets) const;
  /// "name score d m", "name score d +/- h m" with a calibrated interval (one
  /// ASCII spelling of ±, engine/overlay_labels.hpp), "name score d m [lo, hi]"
  /// for an asymmetric one, "name score d m (uncalibrated)" when the
  /// calibration has too few pairs for the level: the overlay and terminal text.
  std::string label(const eval::Detection& d) const;
  /// Intervals at nominal `level` for the detections of a distance-scale head.
  /// A calibration with too few pairs for `level` gives no interval (a
  /// warning here; labels say "uncalibrated"); ConfigError naming
  /// eval.interval_level for a level it cannot compute.
  void set_calibration(eval::IntervalCalibration cal, double level);
  /// Whether detections get an interval (a calibration with enough pairs for its level).
  bool has_intervals() const { return calibration_ && interval_calibrated_; }
  /// The nominal level of the intervals (set_calibration's).
  double interval_level() const { return interval_level_; }
  const std::vector<std::string>& names() const { return names_; }
  /// The camera height (m) the latest predict() estimated, for a model with
  /// the camera-height head (model.camera_height); empty otherwise.
  std::optional<float> camera_height() const { return camera_height_; }

 private:
  model::Yolo model_{nullptr};
  DecodedBackend backend_;
  PredictOptions opt_;
  std::vector<std::string> names_;
  torch::Device device_;
  eval::DistanceEstimator* estimator_;
  std::optional<eval::IntervalCalibration> calibration_;
  double interval_level_ = 0.9, sigma_level_ = 0.6827;
  bool interval_calibrated_ = false;  ///< the calibration has enough pairs for interval_level_
  std::optional<float> camera_height_;
};

struct DetectSummary {
  long frames = 0, detections = 0;
  /// Warnings worth a line in the summary (a video that ended before its
  /// header's frame count: truncated or damaged).
  std::vector<std::string> warnings;
  double seconds = 0;
  std::string out_dir, jsonl;
};

/// `detect/` (or `name/`) next to the weights, or `detect2`, `detect3`, …
/// when taken (as run folders); for an .onnx file outside a run folder
/// `runs/detect/<stem>` (`<stem>2`, … when taken).
std::string default_detect_dir(const std::string& weights, std::string name = "detect");

/// `source`: an image file, a folder of images or a video. Writes
/// `<out>/<stem>.jpg` overlays (videos: `<out>/<stem>.mp4`, frame keys
/// `<stem>_<frame>` in the JSON lines) and `<out>/detections.jsonl` (each line
/// also has the class `name`, and a video frame's `frame` index).
DetectSummary detect_source(Predictor& p, const std::string& source, const std::string& out_dir,
                            bool save_overlays = true, bool progress = true);

}  // namespace omnidist::engine
