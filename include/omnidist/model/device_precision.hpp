#pragma once
// Precision (model/precision.hpp) meets a torch device: what `auto` means on
// it, the dtype, and the one log line that says what was chosen and why.
//
//   auto p = choose_precision(cfg.get<std::string>("precision"), torch::kCPU);
//   if (p != Precision::kFP32) net->set_compute_dtype(to_dtype(p));
#include <torch/torch.h>

#include <string>
#include <vector>

#include "omnidist/model/precision.hpp"
#include "omnidist/model/yolo.hpp"

namespace omnidist::model {

/// Facts about `device` for resolve_precision (CPU: CPUID + oneDNN ISA;
/// CUDA: native bf16 from compute capability).
PrecisionTarget precision_target(const torch::Device& device);
inline PrecisionTarget cpu_precision_target() { return precision_target(torch::kCPU); }
/// Resolves `setting` for `device` and logs "<what> precision: <reason>" once.
Precision choose_precision(const std::string& setting, const torch::Device& device, const std::string& what = "");
torch::Dtype to_dtype(Precision p);
/// Low-precision inference: casts parameters and buffers of `m` to `dtype`
/// (bf16/fp16), except the anchors, which the fp32 decode needs exactly, and
/// the output layers (Detect convolutions, height head, geometric prior),
/// which stay fp32 so the logits and distances keep fp32 precision.
/// forward() then casts its input to `dtype` and still returns levels,
/// decoded boxes and the height in fp32. Eval use only: training keeps fp32
/// weights and runs autocast instead.
void set_compute_dtype(YoloImpl& m, torch::Dtype dtype);
/// The dtype the model computes in (its first layer's weights).
torch::Dtype compute_dtype(const YoloImpl& m);
/// "fp32,bf16" → {"fp32", "bf16"}; "both" → {"fp32", "bf16"}.
std::vector<std::string> split_precisions(const std::string& list);

}  // namespace omnidist::model
