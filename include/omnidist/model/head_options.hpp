#pragma once
// Settings of the outputs a YOLO model adds to the detector: the distance head
// (one channel per anchor, optionally its scale) and the per-image camera-
// height head. Whether each output exists is a YoloOptions flag (distance,
// camera_height); how it is normalised, decoded and conditioned lives here,
// as enums, so the model, loss and export switch on values, not strings.
//
//   YoloOptions o("yolov7-tiny");
//   o.distance_head().d_max(40).norm(DistanceNorm::kLog).uncertainty(DistanceUncertainty::kLaplace);
//   o.camera_height(true).height_head().h_max(8);
//
// The config keys (model.dist_norm, model.distance_head, ...) stay strings;
// parse_* turns them into these values (model/yolo_config.hpp).
#include <torch/arg.h>

#include <string>

#include "omnidist/model/anchor_layout.hpp"

namespace omnidist::model {

/// y = d/d_max (linear) or log(d+1)/log(d_max+1) (log).
enum class DistanceNorm { kLinear, kLog };
/// What the distance channel predicts: the normalised distance itself (the
/// paper), or a bounded correction on the foot-point geometric prior
/// (model/geo_prior.hpp; the model needs set_geo_prior before forward).
enum class DistanceHeadKind { kLearned, kGeometricPrior };
/// The camera height the geometric prior uses: the calibration's, or the
/// height head's prediction (needs camera_height).
enum class PriorHeight { kNominal, kPredicted };

/// "linear" | "log"; "learned" | "geometric_prior"; "nominal" | "predicted"
/// (omnidist::Error naming the value and the choices otherwise).
DistanceNorm parse_distance_norm(const std::string& s);
DistanceHeadKind parse_distance_head_kind(const std::string& s);
PriorHeight parse_prior_height(const std::string& s);
std::string to_string(DistanceNorm n);
std::string to_string(DistanceHeadKind k);
std::string to_string(PriorHeight h);

struct DistanceHeadOptions {
  TORCH_ARG(double, d_max) = 100.0;  ///< metres: the top of the normalised range
  TORCH_ARG(DistanceNorm, norm) = DistanceNorm::kLinear;
  TORCH_ARG(DistanceHeadKind, kind) = DistanceHeadKind::kLearned;
  /// geometric_prior: s, the correction spans ×e^±s.
  TORCH_ARG(double, prior_log_range) = 1.0;
  TORCH_ARG(PriorHeight, prior_height) = PriorHeight::kNominal;
  /// geometric_prior only: a small MLP of the foot point's polar position
  /// (radius ρ/ρ_max, ρ², cos φ, sin φ about the principal point) adds to the
  /// correction logit (zero-initialised; docs/model.md "Polar inputs").
  TORCH_ARG(bool, prior_polar) = false;
  /// One more output per anchor, the distance's log-scale s, when not kNone
  /// (model/anchor_layout.hpp; docs/model.md "Distance uncertainty").
  TORCH_ARG(DistanceUncertainty, uncertainty) = DistanceUncertainty::kNone;
};

struct HeightHeadOptions {
  TORCH_ARG(double, h_max) = 10.0;  ///< metres; height = sigmoid(logit)·h_max
  TORCH_ARG(int, hidden) = 128;     ///< hidden width of the camera-height MLP
};

/// y from metres and back, by the head's norm and d_max (eps 1 keeps y(0) = 0).
double normalize_distance(double d, const DistanceHeadOptions& o);
double denormalize_distance(double y, const DistanceHeadOptions& o);

}  // namespace omnidist::model
