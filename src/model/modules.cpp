#include "omnidist/model/modules.hpp"

#include <regex>

#include "omnidist/core/error.hpp"
#include "omnidist/model/torch_compat.hpp"

namespace omnidist::model {
namespace nn = torch::nn;

// ------------------------------------------------------------- Activation
Activation Activation::parse(const std::string& raw) {
  std::string s;
  for (char c : raw)
    if (c != ' ') s += c;
  if (s == "True" || s == "true" || s == "nn.SiLU()" || s == "SiLU") return silu();
  if (s == "False" || s == "false" || s == "nn.Identity()" || s == "None") return identity();
  if (s == "nn.ReLU()") return {kReLU, 0.0};
  static const std::regex re_leaky(R"(nn\.LeakyReLU\(([0-9.eE+-]*)\))");
  std::smatch m;
  if (std::regex_match(s, m, re_leaky)) return leaky(m[1].str().empty() ? 0.01 : std::stod(m[1].str()));
  throw Error("unsupported activation '" + raw + "' (use True, False, nn.SiLU(), nn.ReLU(), nn.LeakyReLU(a))");
}

std::string Activation::str() const {
  switch (kind) {
    case kIdentity: return "Identity";
    case kSiLU: return "SiLU";
    case kReLU: return "ReLU";
    case kLeakyReLU: {
      std::ostringstream os;
      os << "LeakyReLU(" << slope << ")";
      return os.str();
    }
  }
  return "?";
}

torch::Tensor Activation::operator()(const torch::Tensor& x) const {
  switch (kind) {
    case kIdentity: return x;
    case kSiLU: return torch::silu(x);
    case kReLU: return torch::relu(x);
    case kLeakyReLU: return torch::leaky_relu(x, slope);
  }
  return x;
}

// ------------------------------------------------------------- helpers
nn::BatchNorm2d make_bn(int64_t c) {
  return nn::BatchNorm2d(nn::BatchNorm2dOptions(c).eps(1e-3).momentum(0.03));
}

std::pair<torch::Tensor, torch::Tensor> fold_bn(const torch::Tensor& w, const torch::Tensor& b,
                                                const nn::BatchNorm2dImpl& bn) {
  torch::NoGradGuard ng;
  auto std = (bn.running_var + bn.options.eps()).sqrt();
  auto gamma = bn.weight.defined() ? bn.weight : torch::ones_like(std);
  auto beta = bn.bias.defined() ? bn.bias : torch::zeros_like(std);
  auto scale = gamma / std;
  auto wf = w * scale.reshape({-1, 1, 1, 1});
  auto b0 = b.defined() ? b : torch::zeros_like(bn.running_mean);
  auto bf = beta + (b0 - bn.running_mean) * scale;
  return {wf.contiguous(), bf.contiguous()};
}

double conv2d_flops(const nn::Conv2dImpl& c, int64_t& h, int64_t& w) {
  const auto& o = c.options;
  const auto k = *o.kernel_size(), s = *o.stride(), d = *o.dilation();
  const auto pad = compat::conv_padding(o);
  const int64_t ph = pad[0], pw = pad[1];
  const int64_t ho = (h + 2 * ph - d[0] * (k[0] - 1) - 1) / s[0] + 1;
  const int64_t wo = (w + 2 * pw - d[1] * (k[1] - 1) - 1) / s[1] + 1;
  h = ho;
  w = wo;
  return 2.0 * double(o.in_channels() / o.groups()) * double(k[0] * k[1]) * double(o.out_channels()) *
         double(ho) * double(wo);
}

static nn::Conv2d make_conv2d(int64_t c1, int64_t c2, int64_t k, int64_t s, int64_t p, int64_t g, bool bias) {
  return nn::Conv2d(nn::Conv2dOptions(c1, c2, k).stride(s).padding(p).groups(g).bias(bias));
}

// ------------------------------------------------------------- Conv
void ConvImpl::reset() {
  const auto& o = options;
  const int64_t p = o.p() >= 0 ? o.p() : o.k() / 2;
  conv = register_module("conv", make_conv2d(o.c1(), o.c2(), o.k(), o.s(), p, o.g(), fused_));
  if (!fused_) bn = register_module("bn", make_bn(o.c2()));
}

torch::Tensor ConvImpl::forward(const torch::Tensor& x) {
  if (fused_)
    return int8_.forward(x, *conv, options.act(), [&](const torch::Tensor& xf) {
      auto y = fused_cache_.try_forward(xf, *conv, options.act());
      return y.defined() ? y : options.act()(conv->forward(xf));
    });
  auto y = conv->forward(x);
  if (!fused_) y = bn->forward(y);
  return options.act()(y);
}

void ConvImpl::fuse() {
  if (fused_) return;
  auto [w, b] = fold_bn(conv->weight, conv->bias, *bn);
  const auto& o = options;
  auto fusedconv = make_conv2d(o.c1(), o.c2(), o.k(), o.s(), o.p() >= 0 ? o.p() : o.k() / 2, o.g(), true);
  {
    torch::NoGradGuard ng;
    fusedconv->weight.copy_(w);
    fusedconv->bias.copy_(b);
  }
  fusedconv->to(w.device(), w.scalar_type());
  unregister_module("bn");
  bn = nullptr;
  conv = replace_module("conv", fusedconv);
  fused_ = true;
}

void ConvImpl::pretty_print(std::ostream& os) const {
  os << "Conv(" << options.c1() << ", " << options.c2() << ", k=" << options.k() << ", s=" << options.s()
     << ", act=" << options.act().str() << (fused_ ? ", fused" : "") << ")";
}

// ------------------------------------------------------------- pooling
torch::Tensor same_max_pool(const torch::Tensor& x, int64_t k) {
  if (at::GradMode::is_enabled() || k % 2 == 0 || k <= 1 || x.dim() != 4)
    return torch::max_pool2d(x, {k, k}, {1, 1}, {k / 2, k / 2}, {1, 1});
  // Dilation spelled out: qint8 (s8 activations of int8 inference) takes no
  // one-element shorthand.
  auto cols = torch::max_pool2d(x, {k, 1}, {1, 1}, {k / 2, 0}, {1, 1});
  return torch::max_pool2d(cols, {1, k}, {1, 1}, {0, k / 2}, {1, 1});
}

// ------------------------------------------------------------- Upsample
torch::Tensor UpsampleImpl::forward(const torch::Tensor& x) {
  return torch::upsample_nearest2d(x, {x.size(2) * scale_, x.size(3) * scale_});
}

// ------------------------------------------------------------- SPPCSPC
void SPPCSPCImpl::reset() {
  const auto& o = options;
  const int64_t c_ = static_cast<int64_t>(2 * o.c2() * o.e());
  auto mk = [&](const char* n, int64_t a, int64_t b, int64_t k) {
    return register_module(n, Conv(ConvOptions(a, b, k, 1).act(o.act())));
  };
  cv1 = mk("cv1", o.c1(), c_, 1);
  cv2 = mk("cv2", o.c1(), c_, 1);
  cv3 = mk("cv3", c_, c_, 3);
  cv4 = mk("cv4", c_, c_, 1);
  cv5 = mk("cv5", int64_t(o.k().size() + 1) * c_, c_, 1);
  cv6 = mk("cv6", c_, c_, 3);
  cv7 = mk("cv7", 2 * c_, o.c2(), 1);
}

torch::Tensor SPPCSPCImpl::forward(const torch::Tensor& x) {
  auto x1 = cv4(cv3(cv1(x)));
  std::vector<torch::Tensor> parts{x1};
  // Without autograd, pools of increasing odd sizes cascade (as YOLOv5's
  // SPPF): pool_b(pool_a(x)) = pool_{a+b-1}(x) at stride 1, so 9 = 5∘5 and
  // 13 = 5∘5∘5, each separable. The values are identical; with autograd the
  // official parallel pools run (ties could route gradients differently).
  torch::Tensor prev = x1;  // the largest pool so far, of size prev_k
  int64_t prev_k = 1;
  for (auto k : options.k()) {
    if (!at::GradMode::is_enabled() && k % 2 == 1 && k > prev_k) {
      prev = same_max_pool(prev, k - prev_k + 1);
      prev_k = k;
      parts.push_back(prev);
    } else {
      parts.push_back(same_max_pool(x1, k));
    }
  }
  auto y1 = cv6(cv5(torch::cat(parts, 1)));
  auto y2 = cv2(x);
  return cv7(torch::cat({y1, y2}, 1));
}

void SPPCSPCImpl::fuse() {
  for (auto* c : {&cv1, &cv2, &cv3, &cv4, &cv5, &cv6, &cv7}) (*c)->fuse();
}

double SPPCSPCImpl::flops(int64_t& h, int64_t& w) const {
  int64_t h0 = h, w0 = w, hh = h, ww = w;
  double f = 0;
  for (auto* c : {&cv1, &cv3, &cv4, &cv5, &cv6}) f += (*c)->flops(hh, ww);
  f += cv2->flops(h0, w0);
  f += cv7->flops(hh, ww);
  h = hh;
  w = ww;
  return f;
}

// ------------------------------------------------------------- RepConv
void RepConvImpl::reset() {
  const auto& o = options;
  const int64_t p = o.k() / 2;
  if (fused_) {
    rbr_reparam = register_module("rbr_reparam", make_conv2d(o.c1(), o.c2(), o.k(), o.s(), p, o.g(), true));
    return;
  }
  if (o.c1() == o.c2() && o.s() == 1) rbr_identity = register_module("rbr_identity", make_bn(o.c1()));
  rbr_dense = register_module(
      "rbr_dense", nn::Sequential(make_conv2d(o.c1(), o.c2(), o.k(), o.s(), p, o.g(), false), make_bn(o.c2())));
  rbr_1x1 = register_module(
      "rbr_1x1", nn::Sequential(make_conv2d(o.c1(), o.c2(), 1, o.s(), p - o.k() / 2, o.g(), false), make_bn(o.c2())));
}

torch::Tensor RepConvImpl::forward(const torch::Tensor& x) {
  if (fused_)
    return int8_.forward(x, *rbr_reparam, options.act(), [&](const torch::Tensor& xf) {
      auto y = fused_cache_.try_forward(xf, *rbr_reparam, options.act());
      return y.defined() ? y : options.act()(rbr_reparam->forward(xf));
    });
  auto y = rbr_dense->forward(x) + rbr_1x1->forward(x);
  if (!rbr_identity.is_empty()) y = y + rbr_identity->forward(x);
  return options.act()(y);
}

void RepConvImpl::fuse() {
  if (fused_) return;
  torch::NoGradGuard ng;
  const auto& o = options;
  auto dense_conv = rbr_dense->ptr<nn::Conv2dImpl>(0);
  auto [w3, b3] = fold_bn(dense_conv->weight, {}, *std::dynamic_pointer_cast<nn::BatchNorm2dImpl>(rbr_dense->ptr(1)));
  auto [w1, b1] = fold_bn(rbr_1x1->ptr<nn::Conv2dImpl>(0)->weight, {}, *std::dynamic_pointer_cast<nn::BatchNorm2dImpl>(rbr_1x1->ptr(1)));
  const int64_t pad = o.k() / 2;
  auto w = w3 + torch::constant_pad_nd(w1, {pad, pad, pad, pad});
  auto b = b3 + b1;
  if (!rbr_identity.is_empty()) {
    // Identity as a k×k kernel: 1 at the centre of channel i's own input.
    const int64_t in_per_group = o.c1() / o.g();
    auto id = torch::zeros_like(w3);
    for (int64_t i = 0; i < o.c1(); ++i) id[i][i % in_per_group][pad][pad] = 1.0;
    auto [wi, bi] = fold_bn(id, {}, *rbr_identity);
    w = w + wi;
    b = b + bi;
  }
  auto device = dense_conv->weight.device();
  auto dtype = dense_conv->weight.scalar_type();
  unregister_module("rbr_dense");
  unregister_module("rbr_1x1");
  if (!rbr_identity.is_empty()) unregister_module("rbr_identity");
  rbr_dense = nullptr;
  rbr_1x1 = nullptr;
  rbr_identity = nullptr;
  fused_ = true;
  rbr_reparam = register_module("rbr_reparam", make_conv2d(o.c1(), o.c2(), o.k(), o.s(), pad, o.g(), true));
  rbr_reparam->to(device, dtype);
  rbr_reparam->weight.copy_(w);
  rbr_reparam->bias.copy_(b);
}

double RepConvImpl::flops(int64_t& h, int64_t& w) const {
  if (fused_) return conv2d_flops(*rbr_reparam, h, w);
  int64_t h1 = h, w1 = w;
  double f = conv2d_flops(*rbr_dense->ptr<nn::Conv2dImpl>(0), h, w);
  return f + conv2d_flops(*rbr_1x1->ptr<nn::Conv2dImpl>(0), h1, w1);
}

// ------------------------------------------------------------- Implicit
void ImplicitAImpl::reset() {
  implicit = register_parameter("implicit", torch::empty({1, channels_, 1, 1}));
  torch::NoGradGuard ng;
  implicit.normal_(mean_, std_);
}

void ImplicitMImpl::reset() {
  implicit = register_parameter("implicit", torch::empty({1, channels_, 1, 1}));
  torch::NoGradGuard ng;
  implicit.normal_(mean_, std_);
}

}  // namespace omnidist::model
