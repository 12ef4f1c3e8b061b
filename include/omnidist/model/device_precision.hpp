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

/// LibTorch sends a CPU bf16 convolution (and matmul) to oneDNN when CPUID
/// shows AVX512BW, VL and DQ (ATen's mkldnn_bf16_device_check), whatever
/// ONEDNN_MAX_CPU_ISA says; oneDNN capped below avx512_core has no bf16
/// convolution, and the call fails ("could not create a primitive descriptor
/// iterator"). Whether that is so for these facts:
bool aten_bf16_needs_native_kernels(bool cpu_avx512_bw_vl_dq, const std::string& onednn_isa);
/// Where it is so on this machine, turns LibTorch's oneDNN off (once, with a
/// warning), so that LibTorch's own kernels run bf16, as they do on a CPU
/// without AVX512 (AVX2, e.g. AMD Zen 3); our own oneDNN primitives
/// (fused_conv, int8) check the ISA themselves. Called wherever bf16 is set up
/// on the CPU (choose_precision, set_compute_dtype, the training copy).
/// Returns whether LibTorch's oneDNN is off for this reason.
bool ensure_cpu_bf16_kernels();

/// `device` config value → torch device (auto | cpu | cuda | cuda:N);
/// ConfigError naming `device` for an unknown value or CUDA without CUDA.
c10::Device device_from_string(const std::string& want);
/// Facts about `device` for resolve_precision (CPU: CPUID + oneDNN ISA;
/// CUDA: native bf16 from compute capability).
PrecisionTarget precision_target(const torch::Device& device);
inline PrecisionTarget cpu_precision_target() { return precision_target(torch::kCPU); }
/// Resolves `setting` for `device` and logs "<what> precision: <reason>" once.
Precision choose_precision(const std::string& setting, const torch::Device& device, const std::string& what = "");
torch::Dtype to_dtype(Precision p);
/// "fp32", "bf16", "fp16" for a compute dtype (what metrics.json and results.csv record).
const char* dtype_precision_name(torch::Dtype d);
/// Leading layers a bf16/fp16 inference model keeps in fp32 by default: the
/// stem (yolov7-tiny: the two stride-2 convs; yolov7: the full-resolution
/// conv and the first downsampling). They see the raw image: with them in
/// bf16, scoring 12 fp32 checkpoints in bf16 moved Abs.Err by up to 1.73 %;
/// with them in fp32 by at most 0.95 %, for 6–9 % more bf16 time
/// (docs/performance.md "The fp32 stem").
inline constexpr int kDefaultFp32StemLayers = 2;

/// Low-precision inference: casts parameters and buffers of `m` to `dtype`
/// (bf16/fp16), except the anchors, which the fp32 decode needs exactly, the
/// output layers (Detect convolutions, height head, geometric prior), which
/// stay fp32 so the logits and distances keep fp32 precision, and the first
/// `fp32_stem_layers` layers. forward() casts at each boundary and still
/// returns levels, decoded boxes and the height in fp32. `dtype` = fp32
/// casts everything back. Eval use only: training runs a bf16 copy or
/// autocast instead (engine/low_precision_copy.hpp).
void set_compute_dtype(YoloImpl& m, torch::Dtype dtype, int fp32_stem_layers = kDefaultFp32StemLayers);
/// The dtype the model's body computes in (the last layer before Detect).
torch::Dtype compute_dtype(const YoloImpl& m);
/// "fp32,bf16" → {"fp32", "bf16"}; "both" → {"fp32", "bf16"}.
std::vector<std::string> split_precisions(const std::string& list);

}  // namespace omnidist::model
