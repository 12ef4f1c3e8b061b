#pragma once
// The one place where LibTorch version differences live (docs/architecture.md,
// "Conventions"). Debian ships 1.13 (CPU); CUDA builds use 2.x. Everything
// else in the project calls these helpers instead of version-specific APIs.
#include <torch/torch.h>
#include <torch/version.h>
#include <ATen/autocast_mode.h>
#include <ATen/detail/CUDAHooksInterface.h>

#include <array>
#include <string>
#include <vector>

#define OD_TORCH_AT_LEAST(major, minor) \
  (TORCH_VERSION_MAJOR > (major) ||     \
   (TORCH_VERSION_MAJOR == (major) && TORCH_VERSION_MINOR >= (minor)))

namespace omnidist::model::compat {

/// RAII guard for inference: no autograd, no version counters.
/// `c10::InferenceMode` exists since 1.9; both 1.13 and 2.x have it.
using InferenceGuard = c10::InferenceMode;

/// Serialise an IValue (dict of tensors, strings, ints ...) in the zip format
/// that Python's `torch.load` reads and `torch.save` writes.
inline std::vector<char> pickle_save(const c10::IValue& v) { return torch::pickle_save(v); }
inline c10::IValue pickle_load(const std::vector<char>& bytes) { return torch::pickle_load(bytes); }

/// Whether CPU / any autocast is on in this thread (renamed in 2.4, like the guard below).
inline bool cpu_autocast_enabled() {
#if OD_TORCH_AT_LEAST(2, 4)
  return at::autocast::is_autocast_enabled(at::kCPU);
#else
  return at::autocast::is_cpu_enabled();
#endif
}
inline bool any_autocast_enabled() {
#if OD_TORCH_AT_LEAST(2, 4)
  return cpu_autocast_enabled() || at::autocast::is_autocast_enabled(at::kCUDA);
#else
  return cpu_autocast_enabled() || at::autocast::is_enabled();
#endif
}

/// Mixed-precision (autocast) guard for the CPU or CUDA; a no-op when
/// `enabled` is false. The autocast entry points were renamed in 2.4
/// (`set_autocast_enabled(device, bool)`); 1.13 has per-device functions
/// (`set_cpu_enabled`, `set_autocast_cpu_dtype`). The weight-cast cache is
/// cleared on exit, as Python's `torch.autocast` does.
class AutocastGuard {
 public:
  AutocastGuard(bool enabled, at::DeviceType device, at::ScalarType dtype = at::kBFloat16)
      : enabled_(enabled), device_(device) {
    if (!enabled_) return;
#if OD_TORCH_AT_LEAST(2, 4)
    prev_ = at::autocast::is_autocast_enabled(device_);
    prev_dtype_ = at::autocast::get_autocast_dtype(device_);
    at::autocast::set_autocast_dtype(device_, dtype);
    at::autocast::set_autocast_enabled(device_, true);
#else
    if (device_ == at::kCPU) {
      prev_ = at::autocast::is_cpu_enabled();
      prev_dtype_ = at::autocast::get_autocast_cpu_dtype();
      at::autocast::set_autocast_cpu_dtype(dtype);
      at::autocast::set_cpu_enabled(true);
    } else {
      prev_ = at::autocast::is_enabled();
      prev_dtype_ = at::autocast::get_autocast_gpu_dtype();
      at::autocast::set_autocast_gpu_dtype(dtype);
      at::autocast::set_enabled(true);
    }
#endif
    at::autocast::increment_nesting();
  }
  /// CUDA autocast (the original form).
  explicit AutocastGuard(bool enabled, at::ScalarType dtype = at::kBFloat16)
      : AutocastGuard(enabled, at::kCUDA, dtype) {}
  ~AutocastGuard() {
    if (!enabled_) return;
#if OD_TORCH_AT_LEAST(2, 4)
    at::autocast::set_autocast_enabled(device_, prev_);
    at::autocast::set_autocast_dtype(device_, prev_dtype_);
#else
    if (device_ == at::kCPU) {
      at::autocast::set_cpu_enabled(prev_);
      at::autocast::set_autocast_cpu_dtype(prev_dtype_);
    } else {
      at::autocast::set_enabled(prev_);
      at::autocast::set_autocast_gpu_dtype(prev_dtype_);
    }
#endif
    if (at::autocast::decrement_nesting() == 0) at::autocast::clear_cache();
  }
  AutocastGuard(const AutocastGuard&) = delete;
  AutocastGuard& operator=(const AutocastGuard&) = delete;

 private:
  bool enabled_;
  at::DeviceType device_;
  bool prev_ = false;
  at::ScalarType prev_dtype_ = at::kBFloat16;
};

/// Whether the current CUDA device runs bf16 natively (compute capability
/// >= 8.0). Asked through ATen's CUDA hooks, which exist in CPU-only builds
/// too (they answer false there), so no CUDA header is needed.
inline bool cuda_supports_bf16() {
  return torch::cuda::is_available() && at::detail::getCUDAHooks().supportsBFloat16ConvolutionWithCuDNNv8();
}

/// Input tensor in channels-last (NHWC) memory format; no-op for non-4-D.
inline torch::Tensor to_channels_last(const torch::Tensor& t) {
  return t.dim() == 4 ? t.contiguous(at::MemoryFormat::ChannelsLast) : t;
}

/// Converts every 4-D parameter and buffer of `m` to channels-last in place
/// (oneDNN then picks NHWC kernels; 15-25% faster on this CPU).
inline void module_to_channels_last(torch::nn::Module& m) {
  torch::NoGradGuard ng;
  for (auto& p : m.parameters())
    if (p.dim() == 4) p.set_data(p.data().contiguous(at::MemoryFormat::ChannelsLast));
  for (auto& b : m.buffers())
    if (b.dim() == 4) b.set_data(b.data().contiguous(at::MemoryFormat::ChannelsLast));
}

/// Explicit (h, w) padding of a Conv2d; {0, 0} for the 'valid'/'same' enums.
/// The padding variant is c10::variant before 2.1 and std::variant after.
inline std::array<int64_t, 2> conv_padding(const torch::nn::detail::ConvNdOptions<2>& o) {
#if OD_TORCH_AT_LEAST(2, 1)
  using std::get_if;
#else
  using c10::get_if;
#endif
  if (auto* p = get_if<torch::ExpandingArray<2>>(&o.padding())) return {(**p)[0], (**p)[1]};
  return {0, 0};
}

/// Whether a conv pads with zeros (padding_mode is a c10::variant in 1.13, std:: in 2.x).
inline bool conv_pads_zeros(const torch::nn::detail::ConvNdOptions<2>& o) {
#if OD_TORCH_AT_LEAST(2, 1)
  return std::holds_alternative<torch::enumtype::kZeros>(o.padding_mode());
#else
  return c10::holds_alternative<torch::enumtype::kZeros>(o.padding_mode());
#endif
}

/// "1.13.1"-style version string of the LibTorch we were built against.
inline std::string torch_version() { return TORCH_VERSION; }

}  // namespace omnidist::model::compat
