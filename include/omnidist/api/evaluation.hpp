#pragma once
// Scoring a model, or a prediction set, on a dataset split: AP, precision,
// recall and the distance errors, as `omnidist eval` computes and writes them
// (metrics.json, per_image.csv and the plots; docs/metrics.md).
//
//   omnidist::EvaluateOptions o;
//   o.split = "test";
//   omnidist::Evaluation e = omnidist::evaluate("runs/quickstart/best.ckpt", o);
//   double map50 = e.overall.at("map50"), abs_err = e.overall.at("abs_err");
#include <map>
#include <string>
#include <vector>

namespace omnidist {

struct EvaluateOptions {
  std::string data;    ///< DATASET.yaml ("" = the config's data.dataset)
  std::string split;   ///< "" = data.val_split for a checkpoint, "val" for predictions
  /// Output folder ("" = eval_<split>_<distance> beside the weights, eval_<split> beside the predictions).
  std::string out;
  std::string config;  ///< an experiment file for predictions ("" = the defaults); a checkpoint carries its own
  std::string device;  ///< "" = the config's `device`; cpu | cuda | cuda:N
  bool fuse = true;    ///< fuse Conv+BN for inference
  /// Any other config key as `key=value`, e.g. "eval.distance=geometric".
  std::vector<std::string> overrides;
};

struct Evaluation {
  /// metrics.json's `overall` numbers: precision, recall, map50, map50_95,
  /// abs_err, w_err, cw_abs_err, n_matched, n_pred, … (docs/metrics.md
  /// "Outputs"); one without a value (null there: abs_err when no pair
  /// matched) is absent.
  std::map<std::string, double> overall;
  std::string metrics_json;  ///< the whole metrics.json (per class, per bin, per group, settings)
  std::string metrics_path;  ///< where it was written
};

/// Runs a checkpoint (.ckpt) over the split and scores it.
Evaluation evaluate(const std::string& weights, const EvaluateOptions& options = {});
/// Scores a predictions file (JSON lines `{"image", "class", "score", "bbox",
/// "distance"}` in original pixels, as `omnidist detect` writes) on the split.
Evaluation evaluate_predictions(const std::string& predictions, const EvaluateOptions& options = {});

}  // namespace omnidist
