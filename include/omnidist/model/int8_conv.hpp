#pragma once
// One fused convolution in int8 on the CPU through oneDNN (the library
// LibTorch links; headers from Debian's libdnnl-dev, as model/fused_conv.hpp):
// the input in s8 with its calibrated per-tensor scale (an fp32 input is
// quantized by a oneDNN reorder; an s8 one, a per-tensor qint8 tensor with
// that scale and zero point 0, is read as it is), the weights per output
// channel (symmetric s8), an s8×s8→s32 convolution whose accumulator is
// scaled back with the bias and the activation applied as post-ops in the
// same primitive. The output is fp32, or, with an output scale set, s8
// (a qint8 tensor): the activation's result requantised to that scale in the
// same pass, so that the next int8 convolution (and the concatenations,
// pools and upsamplings between, which LibTorch runs on qint8 tensors)
// reads it without a conversion (docs/performance.md "int8 inference").
//
//   Int8ConvCache c;            // one per module (Int8ConvSlot)
//   c.set_input_scale(0.02f);   // from calibration (model/int8_model.hpp)
//   c.set_output_scale(0.05f);  // optional: s8 output for int8 consumers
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
  Int8ConvCache(const Int8ConvCache& o) : input_scale_(o.input_scale_), output_scale_(o.output_scale_) {}
  Int8ConvCache& operator=(const Int8ConvCache& o) {
    input_scale_ = o.input_scale_;
    output_scale_ = o.output_scale_;
    state_.reset();
    return *this;
  }

  /// The input's quantization step (x ≈ scale · q); 0 switches int8 off.
  void set_input_scale(float s);
  float input_scale() const { return input_scale_; }
  bool active() const { return input_scale_ > 0; }
  /// The output's quantization step: > 0 gives a qint8 output with this
  /// scale, 0 (the default) an fp32 one.
  void set_output_scale(float s);
  float output_scale() const { return output_scale_; }

  /// act(conv(x)) through int8, or an undefined tensor when not handled:
  /// inactive, int8 unavailable, grad mode or autocast on, not a CPU 4-D
  /// channels-last input in fp32 or in qint8 with this cache's input scale,
  /// groups ≠ 1, or no fast oneDNN kernel here.
  torch::Tensor try_forward(const torch::Tensor& x, const torch::nn::Conv2dImpl& conv, const Activation& act);

  /// The weights' per-output-channel scales (max|w| / 127) for `conv`.
  static std::vector<float> weight_scales(const torch::nn::Conv2dImpl& conv);

  struct State;

 private:
  float input_scale_ = 0, output_scale_ = 0;
  std::shared_ptr<State> state_;
};

/// What a Conv / RepConv module carries for int8: the primitives, and an
/// observer that calibration sets to see the module's inputs.
struct Int8ConvSlot {
  Int8ConvCache cache;
  std::function<void(const torch::Tensor&)> observe;
  /// act(conv(x)) for a fused module: in int8 where the cache handles it,
  /// else `fp32` (the module's fp32 path) on x, dequantized where it is
  /// qint8, its result quantized where the cache has an output scale: the
  /// same kind of tensor either way.
  torch::Tensor forward(const torch::Tensor& x, const torch::nn::Conv2dImpl& conv, const Activation& act,
                        const std::function<torch::Tensor(const torch::Tensor&)>& fp32);
};

}  // namespace omnidist::model
