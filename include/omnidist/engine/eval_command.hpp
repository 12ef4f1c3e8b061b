#pragma once
// `omnidist eval` below its flag parsing: the config (a checkpoint's own, or
// the defaults / --config for a predictions file), the dataset split, the
// distance estimator, the default output folder, scoring, and metrics.json
// with per_image.csv and the plots (docs/metrics.md).
//
//   EvalRequest r;
//   r.weights = "runs/y7-d/best.ckpt";
//   EvalOutcome o = run_eval(r);  // runs/y7-d/eval_val_learned/metrics.json
#include <optional>
#include <string>
#include <vector>

#include "omnidist/eval/metrics.hpp"

namespace omnidist::engine {

struct EvalRequest {
  std::optional<std::string> weights;      ///< a checkpoint to run (exactly one of weights / predictions)
  std::optional<std::string> predictions;  ///< a predictions file (JSONL) to score
  std::string data;    ///< dataset; "" = the config's data.dataset
  std::string split;   ///< "" = data.val_split for a checkpoint, "val" for predictions
  /// "" = eval_<split>_<distance>[_shift<px>][_<precision> unless fp32] beside the
  /// weights, eval_<split> beside predictions; numbered 2, 3, ... when taken.
  std::string out;
  std::string config;  ///< experiment config for predictions ("" = defaults); a checkpoint carries its own
  bool fuse = true;
  std::vector<std::string> overrides;  ///< key=value, the flags that set keys included
};

struct EvalOutcome {
  eval::MetricsReport report;
  std::string metrics_path;  ///< the metrics.json written
};

/// Error naming the flag for a request that cannot run (both or neither
/// source, --config with a checkpoint, no dataset).
EvalOutcome run_eval(const EvalRequest& r);
/// The terminal's tables of an evaluation: summary (with groups), per class,
/// per distance bin, and the distance intervals when they were scored.
std::string eval_tables(const eval::MetricsReport& r);

}  // namespace omnidist::engine
