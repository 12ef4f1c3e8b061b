#pragma once
// int8 inference for a checkpoint's model (`precision: int8`,
// model/int8_model.hpp): the calibration images from a dataset, the
// calibration stored in the checkpoint (`omnidist quantize`) so that a
// deployed model needs no data, and the model switched to int8 when loaded
// (docs/performance.md "int8 inference").
//
//   auto cal = quantize_checkpoint("runs/y7-d/best.ckpt", "", "", {});   // stores it
//   auto lm = load_model_checkpoint("runs/y7-d/best.ckpt", torch::kCPU, true, {"precision=int8"});
#include <torch/torch.h>

#include <string>
#include <vector>

#include "omnidist/core/config.hpp"
#include "omnidist/engine/checkpoint_loading.hpp"
#include "omnidist/model/int8_model.hpp"

namespace omnidist::engine {

/// quant.method, quant.percentile and precision_fp32_stem of `cfg`.
model::Int8CalibrationOptions int8_options(const Config& cfg);

/// `n` images of `split` of the dataset at `data_path`, evenly spaced
/// through it (deterministic), letterboxed to imgsz × imgsz, as [1, 3, H, W]
/// fp32 in [0, 1]. Undecodable images are skipped with a counted warning.
std::vector<torch::Tensor> calibration_images(const std::string& data_path, const std::string& split, int n,
                                              int imgsz);

/// Calibrates the checkpoint's fused fp32 model on quant.calib_images images
/// of `split` (default: data.train_split) of `data` (default: the
/// checkpoint's dataset) and writes the checkpoint with the calibration to
/// `out` (default: in place, atomically).
model::Int8Calibration quantize_checkpoint(const std::string& weights, const std::string& data,
                                           const std::string& split, const std::string& out,
                                           const std::vector<std::string>& overrides);

/// Switches a loaded, fused fp32 model to int8: with the checkpoint's stored
/// calibration, else one made now on the dataset of its config (logged).
/// Error naming `source` when there is neither.
void prepare_int8(LoadedModel& lm, const std::string& source);

}  // namespace omnidist::engine
