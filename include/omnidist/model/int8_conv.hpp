#pragma once
// One fused convolution in int8 on the CPU through oneDNN (the library
// LibTorch links; headers from Debian's libdnnl-dev, as model/fused_conv.hpp):
// the fp32 input quantized per tensor to s8 with its calibrated scale, the
// weights per output channel (symmetric s8), an s8×s8→s32 convolution whose
// output is scaled back to fp32 with the bias and the activation applied as
// post-ops in the same primitive. The output stays fp32, so every layer
// between convolutions (concat, pooling, upsampling, Detect) runs unchanged
// (docs/performance.md "int8 inference").
//
//   Int8ConvCache c;            // one per module (Int8ConvSlot)
//   c.set_input_scale(0.02f);   // from calibration (model/int8_model.hpp)
//   auto y = c.try_forward(x, *conv, act);   // undefined: not handled, run fp32
#include <torch/torch.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace omnidist::model {

struct Activation;

/// "" when this build and CPU run oneDNN int8 convolutions, else why not
/// (built without oneDNN; a CPU below AVX2, where oneDNN has only reference
/// int8 kernels; OMNIDIST_INT8=0 or set_int8_enabled(false), which simulate that).
std::string int8_unavailable_reason();
inline bool int8_available() { return int8_unavailable_reason().empty(); }
/// Switches the int8 path off (true again restores what the machine offers).
void set_int8_enabled(bool on);

/// Per-module int8 primitives, one per input shape, and the weights quantized
/// and reordered for them. A copy keeps the input scale and starts without
/// primitives (a clone owns other weights).
class Int8ConvCache {
 public:
  Int8ConvCache() = default;
  Int8ConvCache(const Int8ConvCache& o) : input_scale_(o.input_scale_) {}
  Int8ConvCache& operator=(const Int8ConvCache& o) {
    input_scale_ = o.input_scale_;
    state_.reset();
    return *this;
  }

  /// The input's quantization step (x ≈ scale · q); 0 switches int8 off.
  void set_input_scale(float s);
  float input_scale() const { return input_scale_; }
  bool active() const { return input_scale_ > 0; }

  /// act(conv(x)) through int8, or an undefined tensor when not handled:
  /// inactive, int8 unavailable, grad mode or autocast on, not a CPU fp32
  /// 4-D channels-last input, groups ≠ 1, or no fast oneDNN kernel here.
  torch::Tensor try_forward(const torch::Tensor& x, const torch::nn::Conv2dImpl& conv, const Activation& act);

  /// The weights' per-output-channel scales (max|w| / 127) for `conv`.
  static std::vector<float> weight_scales(const torch::nn::Conv2dImpl& conv);

  struct State;

 private:
  float input_scale_ = 0;
  std::shared_ptr<State> state_;
};

/// What a Conv / RepConv module carries for int8: the primitives, and an
/// observer that calibration sets to see the module's inputs.
struct Int8ConvSlot {
  Int8ConvCache cache;
  std::function<void(const torch::Tensor&)> observe;
};

}  // namespace omnidist::model
