#include "omnidist/model/device_precision.hpp"

#include <spdlog/spdlog.h>
#include <torch/cuda.h>

#include <sstream>

#include "omnidist/core/error.hpp"
#include "omnidist/model/int8_conv.hpp"
#include "omnidist/model/torch_compat.hpp"

namespace omnidist::model {

bool aten_bf16_needs_native_kernels(bool cpu_avx512_bw_vl_dq, const std::string& onednn_isa) {
  // avx512_core and above run bf16 convolutions (emulated below avx512_core_bf16).
  const bool isa_without_bf16_conv =
      onednn_isa == "sse41" || onednn_isa == "avx" || onednn_isa == "avx2" || onednn_isa == "avx2_vnni";
  return cpu_avx512_bw_vl_dq && isa_without_bf16_conv;
}

bool ensure_cpu_bf16_kernels() {
  static const bool off = [] {
    bool avx512 = false;
#if defined(__x86_64__) || defined(__i386__)
    __builtin_cpu_init();
    avx512 = __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl") &&
             __builtin_cpu_supports("avx512dq");
#endif
    const std::string isa = detect_cpu_bf16().onednn_isa;
    if (!aten_bf16_needs_native_kernels(avx512, isa)) return false;
    at::globalContext().setUserEnabledMkldnn(false);
    spdlog::warn("bf16 on this CPU: oneDNN runs at {} (ONEDNN_MAX_CPU_ISA), which has no bf16 convolution, while "
                 "LibTorch would send bf16 convolutions to it; LibTorch's own kernels run every convolution instead",
                 isa);
    return true;
  }();
  return off;
}

c10::Device device_from_string(const std::string& want) {
  if (want == "cpu") return c10::kCPU;
  if (want == "auto") return torch::cuda::is_available() ? c10::Device(c10::kCUDA) : c10::Device(c10::kCPU);
  if (want.rfind("cuda", 0) == 0) {
    if (!torch::cuda::is_available()) throw ConfigError("device", "CUDA requested but this LibTorch/machine has none");
    return c10::Device(want);
  }
  throw ConfigError("device", "unknown device '" + want + "' (auto|cpu|cuda|cuda:N)");
}

PrecisionTarget precision_target(const torch::Device& device) {
  PrecisionTarget t;
  t.cuda = device.is_cuda();
  if (t.cuda) t.cuda_bf16 = compat::cuda_supports_bf16();
  else t.cpu = detect_cpu_bf16();
  if (!t.cuda) {
    t.int8_reason = int8_unavailable_reason();
    t.cpu_int8 = t.int8_reason.empty();
  }
  return t;
}

Precision choose_precision(const std::string& setting, const torch::Device& device, const std::string& what) {
  const auto c = resolve_precision(setting, precision_target(device));
  if (c.precision == Precision::kBF16 && device.is_cpu()) ensure_cpu_bf16_kernels();
  spdlog::info("{}precision on {}: {}", what.empty() ? "" : what + " ", device.str(), c.reason);
  return c.precision;
}

torch::Dtype to_dtype(Precision p) {
  switch (p) {
    case Precision::kBF16: return torch::kBFloat16;
    case Precision::kFP16: return torch::kHalf;
    case Precision::kFP32: break;
    case Precision::kINT8: break;  // fp32 between the int8 convolutions (model/int8_model.hpp)
  }
  return torch::kFloat;
}

std::vector<std::string> split_precisions(const std::string& list) {
  if (list == "both") return {"fp32", "bf16"};
  std::vector<std::string> out;
  std::stringstream ss(list);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

const char* dtype_precision_name(torch::Dtype d) {
  if (d == torch::kBFloat16) return "bf16";
  if (d == torch::kHalf) return "fp16";
  if (d == torch::kFloat) return "fp32";
  return "other";
}

}  // namespace omnidist::model
