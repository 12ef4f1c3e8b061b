#pragma once
// The Predictor a command runs from `--weights`: our checkpoint (the model,
// its config with the command's overrides, class names, and the distance
// estimator `eval.distance` names) or an exported ONNX file through OpenCV
// DNN (names, input size and d_max from its metadata; the learned distance
// only). `detect` and `track` share it.
//
//   auto lp = load_predictor("runs/x/best.ckpt", {"detect.conf=0.3"}, "");
//   auto dets = lp.predictor->predict(cv::imread("a.jpg"));
#include <memory>
#include <string>
#include <vector>

#include "omnidist/core/config.hpp"
#include "omnidist/engine/predictor.hpp"
#include "omnidist/eval/distance_estimator.hpp"

namespace omnidist::engine {

struct LoadedPredictor {
  Config cfg;  ///< the checkpoint's config with the overrides (ONNX: the defaults with them)
  std::unique_ptr<eval::DistanceEstimator> estimator;  ///< owned; null = the learned head
  std::unique_ptr<Predictor> predictor;
  std::shared_ptr<void> backend;  ///< keeps an ONNX runner alive
};

/// `data_flag`: a DATASET.yaml for class names and the calibration the
/// geometric / depth-model estimators need ("" = the checkpoint's dataset).
LoadedPredictor load_predictor(const std::string& weights, const std::vector<std::string>& overrides,
                               const std::string& data_flag);

}  // namespace omnidist::engine
