#pragma once
// What a command works on, resolved once from its config and the command
// line's --data: the dataset and its splits, how much of a split, the device,
// the inference precision and its fp32 stem. These keys (data.dataset,
// data.train_split, data.val_split, data.max_images, device, precision,
// precision_fp32_stem) are read here and nowhere else in the engine: a
// command makes one RunInputs from its resolved config and passes it down
// (the thread count is core/runtime's apply_runtime, the train.* keys
// engine/train_settings.hpp).
//
//   const RunInputs in = RunInputs::from_config(lm.cfg, data_flag);
//   auto ds = in.open_split(in.val_split, "calibrate");   // the first data.max_images
//   Evaluator ev(lm.model, eo, in.torch_device());
#include <c10/core/Device.h>

#include <string>

#include "omnidist/eval/distance_estimator.hpp"

namespace omnidist::engine {

struct RunInputs {
  std::string dataset;                   ///< data.dataset, or --data when given ("" when neither)
  std::string train_split = "train";     ///< data.train_split
  std::string val_split = "val";         ///< data.val_split
  int max_images = 0;                    ///< data.max_images: the first N images of a split (<= 0: all)
  std::string device = "cpu";            ///< device, as configured (cpu, cuda, cuda:N)
  std::string precision = "fp32";        ///< precision: inference precision as configured (auto resolves per device)
  int fp32_stem = 0;                     ///< precision_fp32_stem: leading layers kept fp32 in bf16/fp16 inference

  /// `data_flag`: a command line's --data, which replaces data.dataset.
  static RunInputs from_config(const Config& cfg, const std::string& data_flag = "");
  c10::Device torch_device() const;
  /// `split` of the dataset, cut to its first max_images; an Error
  /// "`command`: --data DATASET.yaml is required" when there is no dataset.
  data::Dataset open_split(const std::string& split, const std::string& command) const;
  /// What a distance estimator of dataset `ds` is made from: `cfg` (its
  /// options), `d_max`, and this run's device and precision.
  eval::EstimatorInputs estimator_inputs(const Config& cfg, const data::Dataset& ds, double d_max) const {
    return {cfg, ds, d_max, device, precision};
  }
};

}  // namespace omnidist::engine
