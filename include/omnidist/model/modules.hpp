#pragma once
// YOLOv7 building blocks in LibTorch's own style: an Options struct with
// chained setters, an `XImpl : Cloneable<XImpl>` with reset()/forward(), and
// TORCH_MODULE(X). Submodule names mirror the official state_dict keys
// (`conv`, `bn`, `cv1`..`cv7`, `rbr_dense.0`, `rbr_reparam`, `implicit`).
//
//   Conv c(ConvOptions(3, 32, 3, 2).act(Activation::leaky(0.1)));
//   auto y = c(torch::randn({1, 3, 64, 64}));   // [1, 32, 32, 32]
#include <torch/torch.h>

#include <string>
#include <vector>

#include "omnidist/model/fused_conv.hpp"
#include "omnidist/model/int8_conv.hpp"

namespace omnidist::model {

/// Activation of a Conv / RepConv, from the YAML's `act` argument.
struct Activation {
  enum Kind { kIdentity, kSiLU, kLeakyReLU, kReLU };
  Kind kind = kSiLU;
  double slope = 0.1;
  static Activation silu() { return {kSiLU, 0.0}; }
  static Activation leaky(double s) { return {kLeakyReLU, s}; }
  static Activation identity() { return {kIdentity, 0.0}; }
  /// "True" (SiLU, the default), "False"/"nn.Identity()", "nn.SiLU()",
  /// "nn.LeakyReLU(0.1)", "nn.ReLU()"; throws on anything else.
  static Activation parse(const std::string& s);
  std::string str() const;
  torch::Tensor operator()(const torch::Tensor& x) const;
};

/// BatchNorm2d with the official YOLOv7 settings (eps 1e-3, momentum 0.03).
torch::nn::BatchNorm2d make_bn(int64_t channels);
/// Conv weight/bias with a following BatchNorm folded in (bias may be undefined).
std::pair<torch::Tensor, torch::Tensor> fold_bn(const torch::Tensor& weight, const torch::Tensor& bias,
                                                const torch::nn::BatchNorm2dImpl& bn);
/// 2·Cin/groups·k²·Cout·Hout·Wout for a Conv2d at input size h×w; updates h, w.
double conv2d_flops(const torch::nn::Conv2dImpl& conv, int64_t& h, int64_t& w);

// --------------------------------------------------------------------- Conv
struct ConvOptions {
  ConvOptions(int64_t c1, int64_t c2, int64_t k = 1, int64_t s = 1) : c1_(c1), c2_(c2), k_(k), s_(s) {}
  TORCH_ARG(int64_t, c1);
  TORCH_ARG(int64_t, c2);
  TORCH_ARG(int64_t, k);
  TORCH_ARG(int64_t, s);
  TORCH_ARG(int64_t, p) = -1;  ///< -1: "same" padding k/2 (official autopad)
  TORCH_ARG(int64_t, g) = 1;
  TORCH_ARG(Activation, act) = Activation::silu();
};

/// Conv2d(bias=False) + BN + activation. After fuse(): Conv2d(bias=True) + act.
class ConvImpl : public torch::nn::Cloneable<ConvImpl> {
 public:
  explicit ConvImpl(ConvOptions o) : options(std::move(o)) { reset(); }
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);
  void fuse();
  bool fused() const { return fused_; }
  double flops(int64_t& h, int64_t& w) const { return conv2d_flops(*conv, h, w); }
  void pretty_print(std::ostream& os) const override;
  /// int8 inference and calibration (model/int8_model.hpp); used after fuse().
  Int8ConvSlot& int8() { return int8_; }
  /// The convolution int8 runs: `conv` (after fuse(), with the BN folded in).
  torch::nn::Conv2dImpl& fused_conv() { return *conv; }

  ConvOptions options;
  torch::nn::Conv2d conv{nullptr};
  torch::nn::BatchNorm2d bn{nullptr};

 private:
  bool fused_ = false;
  FusedConvCache fused_cache_;  ///< oneDNN conv+act primitives (inference, after fuse())
  Int8ConvSlot int8_;
};
TORCH_MODULE(Conv);

// ------------------------------------------------------------------- Concat
/// Concatenation of several inputs along `dim` (channels).
class ConcatImpl : public torch::nn::Cloneable<ConcatImpl> {
 public:
  explicit ConcatImpl(int64_t dim = 1) : dim_(dim) {}
  void reset() override {}
  torch::Tensor forward(const std::vector<torch::Tensor>& xs) { return torch::cat(xs, dim_); }
  int64_t dim() const { return dim_; }

 private:
  int64_t dim_;
};
TORCH_MODULE(Concat);

// ----------------------------------------------------------------- MP / SP
/// MaxPool(k, stride k): halves the resolution (official `MP`, k = 2).
class MPImpl : public torch::nn::Cloneable<MPImpl> {
 public:
  explicit MPImpl(int64_t k = 2) : k_(k) {}
  void reset() override {}
  torch::Tensor forward(const torch::Tensor& x) { return torch::max_pool2d(x, {k_, k_}, {k_, k_}, {0, 0}, {1, 1}); }
  int64_t k() const { return k_; }

 private:
  int64_t k_;
};
TORCH_MODULE(MP);

/// max_pool2d(x, k, stride 1, padding k/2) for odd k. Without autograd it
/// runs separably (a k×1 then a 1×k pass: 2k comparisons per output instead
/// of k²), which gives the same values: a max over a rectangle is the max
/// of the maxima of its columns, and the padding is −∞ either way.
torch::Tensor same_max_pool(const torch::Tensor& x, int64_t k);

/// MaxPool(k, stride s, padding k/2): keeps the resolution at s = 1 (official `SP`).
class SPImpl : public torch::nn::Cloneable<SPImpl> {
 public:
  explicit SPImpl(int64_t k = 3, int64_t s = 1) : k_(k), s_(s) {}
  void reset() override {}
  torch::Tensor forward(const torch::Tensor& x) {
    if (s_ == 1) return same_max_pool(x, k_);
    return torch::max_pool2d(x, {k_, k_}, {s_, s_}, {k_ / 2, k_ / 2}, {1, 1});
  }
  int64_t k() const { return k_; }
  int64_t s() const { return s_; }

 private:
  int64_t k_, s_;
};
TORCH_MODULE(SP);

// ----------------------------------------------------------------- Upsample
/// Nearest-neighbour upsampling by an integer factor (official nn.Upsample(None, 2, 'nearest')).
class UpsampleImpl : public torch::nn::Cloneable<UpsampleImpl> {
 public:
  explicit UpsampleImpl(int64_t scale = 2) : scale_(scale) {}
  void reset() override {}
  torch::Tensor forward(const torch::Tensor& x);
  int64_t scale() const { return scale_; }

 private:
  int64_t scale_;
};
TORCH_MODULE(Upsample);

// ------------------------------------------------------------------ SPPCSPC
struct SPPCSPCOptions {
  SPPCSPCOptions(int64_t c1, int64_t c2) : c1_(c1), c2_(c2) {}
  TORCH_ARG(int64_t, c1);
  TORCH_ARG(int64_t, c2);
  TORCH_ARG(double, e) = 0.5;
  TORCH_ARG(std::vector<int64_t>, k) = std::vector<int64_t>{5, 9, 13};
  TORCH_ARG(Activation, act) = Activation::silu();
};

/// CSP spatial pyramid pooling (cv1..cv7, pools 5/9/13, c_ = int(2·c2·e)).
class SPPCSPCImpl : public torch::nn::Cloneable<SPPCSPCImpl> {
 public:
  explicit SPPCSPCImpl(SPPCSPCOptions o) : options(std::move(o)) { reset(); }
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);
  void fuse();
  double flops(int64_t& h, int64_t& w) const;

  SPPCSPCOptions options;
  Conv cv1{nullptr}, cv2{nullptr}, cv3{nullptr}, cv4{nullptr}, cv5{nullptr}, cv6{nullptr}, cv7{nullptr};
};
TORCH_MODULE(SPPCSPC);

// ------------------------------------------------------------------ RepConv
struct RepConvOptions {
  RepConvOptions(int64_t c1, int64_t c2, int64_t k = 3, int64_t s = 1) : c1_(c1), c2_(c2), k_(k), s_(s) {}
  TORCH_ARG(int64_t, c1);
  TORCH_ARG(int64_t, c2);
  TORCH_ARG(int64_t, k);
  TORCH_ARG(int64_t, s);
  TORCH_ARG(int64_t, g) = 1;
  TORCH_ARG(Activation, act) = Activation::silu();
};

/// RepVGG block: act(rbr_dense(x) + rbr_1x1(x) + rbr_identity(x)); fuse()
/// reparameterises the three branches into one 3×3 conv `rbr_reparam`.
class RepConvImpl : public torch::nn::Cloneable<RepConvImpl> {
 public:
  explicit RepConvImpl(RepConvOptions o) : options(std::move(o)) { reset(); }
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);
  void fuse();
  bool fused() const { return fused_; }
  double flops(int64_t& h, int64_t& w) const;
  /// int8 inference and calibration (model/int8_model.hpp); used after fuse().
  Int8ConvSlot& int8() { return int8_; }
  /// The convolution int8 runs: `rbr_reparam` (after fuse()).
  torch::nn::Conv2dImpl& fused_conv() { return *rbr_reparam; }

  RepConvOptions options;
  torch::nn::Sequential rbr_dense{nullptr}, rbr_1x1{nullptr};
  torch::nn::BatchNorm2d rbr_identity{nullptr};  ///< only when c1 == c2 and s == 1
  torch::nn::Conv2d rbr_reparam{nullptr};        ///< only after fuse()

 private:
  bool fused_ = false;
  FusedConvCache fused_cache_;  ///< oneDNN conv+act primitives (inference, after fuse())
  Int8ConvSlot int8_;
};
TORCH_MODULE(RepConv);

// ---------------------------------------------------------------- Implicit
/// Learned additive per-channel term (YOLOR): x + implicit, init N(mean, std).
class ImplicitAImpl : public torch::nn::Cloneable<ImplicitAImpl> {
 public:
  explicit ImplicitAImpl(int64_t channels, double mean = 0.0, double std = 0.02)
      : channels_(channels), mean_(mean), std_(std) { reset(); }
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x) { return x + implicit; }
  torch::Tensor implicit;

 private:
  int64_t channels_;
  double mean_, std_;
};
TORCH_MODULE(ImplicitA);

/// Learned multiplicative per-channel term (YOLOR): x · implicit, init N(1, .02).
class ImplicitMImpl : public torch::nn::Cloneable<ImplicitMImpl> {
 public:
  explicit ImplicitMImpl(int64_t channels, double mean = 1.0, double std = 0.02)
      : channels_(channels), mean_(mean), std_(std) { reset(); }
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x) { return x * implicit; }
  torch::Tensor implicit;

 private:
  int64_t channels_;
  double mean_, std_;
};
TORCH_MODULE(ImplicitM);

}  // namespace omnidist::model
