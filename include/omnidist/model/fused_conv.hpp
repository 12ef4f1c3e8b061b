#pragma once
// Inference convolution + bias + activation as one oneDNN primitive (the
// activation is a post-op applied while the output tile is still in
// registers), for fused Conv / RepConv modules on the CPU
// (docs/performance.md "Fused convolution + activation").
//
// Why: in LibTorch 1.13 the activation is a separate pass over memory, and
// its bf16 kernels are slow — SiLU took a third of yolov7's bf16 forward.
// LibTorch 1.13 does not expose oneDNN's post-ops in C++, so this calls
// oneDNN (the libdnnl.so.2 LibTorch itself links) directly. It is compiled
// only when the oneDNN headers are found (OMNIDIST_HAVE_ONEDNN; Debian's
// libdnnl-dev) and picked at run time; anything it does not handle returns
// an undefined tensor and the caller runs LibTorch's conv2d + activation.
//
//   FusedConvCache cache;                       // one per module
//   auto y = cache.try_forward(x, *conv, act);  // undefined: not handled
//   if (!y.defined()) y = act(conv->forward(x));
#include <torch/torch.h>

#include <memory>
#include <string>

namespace omnidist::model {

struct Activation;

/// True when this build has the oneDNN path (OMNIDIST_HAVE_ONEDNN).
bool fused_conv_available();
/// Whether try_forward is used: available and switched on. On by default;
/// the environment variable OMNIDIST_FUSED_CONV=0 switches it off at start.
bool fused_conv_enabled();
void set_fused_conv_enabled(bool on);
/// One line for the log: "oneDNN 2.6.3 conv+activation post-ops" or why not.
std::string fused_conv_status();

/// Per-module cache of oneDNN primitives (one per input shape) and of the
/// weights reordered into the primitive's preferred layout. The weights are
/// re-read when the parameter's storage or version counter changes. A copy
/// (Cloneable::clone) starts empty: the clone owns different weights.
class FusedConvCache {
 public:
  FusedConvCache() = default;
  FusedConvCache(const FusedConvCache&) {}
  FusedConvCache& operator=(const FusedConvCache&) {
    state_.reset();
    return *this;
  }

  /// act(conv(x)) in one primitive, or an undefined tensor when this call is
  /// not handled: built without oneDNN, switched off, grad mode or autocast
  /// on, not a CPU fp32/bf16 4-D channels-last input, groups ≠ 1, or no fast
  /// oneDNN kernel for the shape (its reference kernels are not used).
  torch::Tensor try_forward(const torch::Tensor& x, const torch::nn::Conv2dImpl& conv, const Activation& act);

  struct State;

 private:
  std::shared_ptr<State> state_;
};

}  // namespace omnidist::model
