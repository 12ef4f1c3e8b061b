#pragma once
// How far a bf16 result may be from fp32's, from bf16's arithmetic rather
// than from one CPU's results. One rounding to bf16 is within u = 2^-8
// relative (8 significant bits). A convolution trained in bf16 rounds its
// input, its weights, its output and the gradient coming back (4 roundings);
// through L such layers independent rounding errors add up like a random
// walk, to a relative RMS of about u·sqrt(4·L). CPUs differ in how often
// they round in between (native AVX512-BF16 accumulates in fp32; emulated
// bf16 rounds more), so the tolerance is twice that estimate: wrong
// gradients (missing, of another parameter, scaled by a world size) are off
// by 100 % or more.
#include <torch/torch.h>

#include <cmath>

namespace omnidist::test {

inline int conv_layers(const torch::nn::Module& m) {
  int n = 0;
  for (const auto& sub : m.modules(/*include_self=*/false)) n += dynamic_cast<torch::nn::Conv2dImpl*>(sub.get()) != nullptr;
  return n;
}

/// Relative (L2) tolerance of a bf16 forward + backward through `layers` convolutions.
inline double bf16_training_tolerance(int layers) { return 2.0 * std::ldexp(1.0, -8) * std::sqrt(4.0 * layers); }

/// ||a − b|| / ||b||.
inline double relative_l2(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).norm().item<double>() / (b.norm().item<double>() + 1e-30);
}

}  // namespace omnidist::test
