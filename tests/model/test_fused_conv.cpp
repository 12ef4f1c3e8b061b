// The oneDNN conv + activation primitive (model/fused_conv.hpp) against
// LibTorch's conv2d followed by the activation: every activation, 1×1 / 3×3,
// stride 1 / 2, fp32 and bf16; when it declines; weight updates and clones;
// whole fused models.
#include "model_test_util.hpp"

#include <dlfcn.h>

#include "omnidist/core/runtime.hpp"
#include "omnidist/model/fused_conv.hpp"
#include "omnidist/model/precision.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "omnidist/model/yolo.hpp"
#include "test_support.hpp"

using namespace omnidist::model;
using omnidist::test::cfg_path;
using omnidist::test::fused_conv;

namespace {
double max_abs(const torch::Tensor& t) { return t.abs().max().item<double>(); }

/// LibTorch's reference: conv2d, then the activation (in the tensors' dtype).
torch::Tensor reference(const torch::Tensor& x, const torch::nn::Conv2dImpl& conv, const Activation& act) {
  return act(torch::conv2d(x, conv.weight, conv.bias, *conv.options.stride(), compat::conv_padding(conv.options)));
}

struct FusedConvSwitch {  // restores the process-wide switch
  bool was = fused_conv_enabled();
  ~FusedConvSwitch() { set_fused_conv_enabled(was); }
};
}  // namespace

TEST_CASE("fused conv + activation equals conv2d then the activation (fp32)", "[model][fused_conv]") {
  omnidist::setup_threads(0);
  torch::manual_seed(3);
  const std::vector<Activation> acts = {Activation::silu(), Activation::leaky(0.1), Activation{Activation::kReLU, 0},
                                        Activation::identity()};
  for (const auto& act : acts)
    for (int64_t k : {1, 3})
      for (int64_t s : {1, 2}) {
        INFO(act.str() << " k" << k << " s" << s);
        auto c = fused_conv(16, 24, k, s, act);
        auto x = compat::to_channels_last(torch::randn({2, 16, 19, 21}));
        compat::InferenceGuard g;
        FusedConvCache cache;
        auto y = cache.try_forward(x, *c->conv, act);
        if (!fused_conv_available()) {
          CHECK_FALSE(y.defined());  // this build has no oneDNN headers
          continue;
        }
        REQUIRE(y.defined());
        auto ref = reference(x, *c->conv, act);
        REQUIRE(y.sizes() == ref.sizes());
        CHECK(y.is_contiguous(at::MemoryFormat::ChannelsLast));
        CHECK(max_abs(y - ref) <= 1e-5 * (1 + max_abs(ref)));
        // The module takes the same path (and agrees with itself on a second call).
        CHECK(torch::allclose(c(x), y, 0, 1e-6));
        CHECK(torch::equal(cache.try_forward(x, *c->conv, act), y));
      }
}

TEST_CASE("fused conv in bf16: one rounding, within bf16 precision of exact fp32", "[model][fused_conv]") {
  if (!fused_conv_available()) {
    // A wheel's LibTorch links oneDNN statically, with no shared library to
    // reuse: that build leaves the path out (cmake/torch_flavour.cmake).
    if (void* h = ::dlopen("libdnnl.so.2", RTLD_NOW | RTLD_NOLOAD)) {
      ::dlclose(h);
      OD_SKIP_MISSING("oneDNN headers (libdnnl-dev): this build has no fused path");
    }
    WARN("OMNIDIST-SKIPPED (this build): LibTorch shares no oneDNN library, so this build has no fused path");
    return;
  }
  // oneDNN's own word on the ISA it runs (ONEDNN_MAX_CPU_ISA=AVX2 lowers it):
  // without bf16 instructions it has no fast bf16 kernel, and the path declines.
  const std::string isa = detect_cpu_bf16().onednn_isa;
  if (isa.find("bf16") == std::string::npos && isa.find("amx") == std::string::npos)
    OD_SKIP_CPU("no native bf16 in oneDNN's ISA ('" << isa << "'): the fused path declines bf16");
  omnidist::setup_threads(0);
  torch::manual_seed(4);
  for (const auto& act : {Activation::silu(), Activation::leaky(0.1)}) {
    INFO(act.str());
    auto c = fused_conv(32, 48, 3, 1, act);
    auto xb = compat::to_channels_last(torch::randn({1, 32, 24, 24})).to(torch::kBFloat16);
    // Truth: the same bf16 inputs and weights, computed in fp32.
    torch::Tensor exact;
    {
      compat::InferenceGuard g;
      exact = act(torch::conv2d(xb.to(torch::kFloat), c->conv->weight.to(torch::kBFloat16).to(torch::kFloat),
                                c->conv->bias, 1, 1));
    }
    c->to(torch::kBFloat16);
    compat::InferenceGuard g;
    FusedConvCache cache;
    auto y = cache.try_forward(xb, *c->conv, act);
    REQUIRE(y.defined());
    CHECK(y.scalar_type() == torch::kBFloat16);
    const double err_fused = max_abs(y.to(torch::kFloat) - exact);
    // bf16 keeps 8 significant bits: one rounding is within 2^-8 relative.
    CHECK(err_fused <= std::ldexp(1.0, -8) * max_abs(exact));
    // LibTorch rounds the conv output to bf16, then the activation's result again.
    const double err_separate = max_abs(reference(xb, *c->conv, act).to(torch::kFloat) - exact);
    CHECK(err_fused <= err_separate);
  }
}

TEST_CASE("fused conv declines what it does not handle", "[model][fused_conv]") {
  omnidist::setup_threads(0);
  FusedConvSwitch restore;
  auto act = Activation::silu();
  auto c = fused_conv(8, 8, 3, 1, act);
  auto x = compat::to_channels_last(torch::randn({1, 8, 10, 10}));
  FusedConvCache cache;
  {
    torch::Tensor y;
    {
      compat::InferenceGuard g;
      y = cache.try_forward(x, *c->conv, act);
    }
    CHECK(y.defined() == fused_conv_available());  // the baseline case is handled where built
  }
  CHECK_FALSE(cache.try_forward(x, *c->conv, act).defined());  // grad mode on: autograd needs LibTorch's ops
  compat::InferenceGuard g;
  CHECK_FALSE(cache.try_forward(x.contiguous(), *c->conv, act).defined());  // NCHW input
  CHECK_FALSE(cache.try_forward(x.to(torch::kDouble), *c->conv, act).defined());
  {
    compat::AutocastGuard ac(true, at::kCPU);
    CHECK_FALSE(cache.try_forward(x, *c->conv, act).defined());  // autocast decides the dtype itself
  }
  {
    Conv grouped(ConvOptions(8, 8, 3, 1).g(2));
    grouped->eval();
    grouped->fuse();
    CHECK_FALSE(cache.try_forward(x, *grouped->conv, act).defined());
  }
  set_fused_conv_enabled(false);
  CHECK_FALSE(fused_conv_enabled());
  CHECK_FALSE(cache.try_forward(x, *c->conv, act).defined());
  // Switched off, the module still computes the same thing through LibTorch.
  CHECK(torch::allclose(c(x), reference(x, *c->conv, act), 1e-5, 1e-5));
}

TEST_CASE("fused conv follows weight updates, input sizes and clones", "[model][fused_conv]") {
  omnidist::setup_threads(0);
  torch::manual_seed(5);
  auto act = Activation::leaky(0.1);
  auto c = fused_conv(8, 16, 3, 2, act);
  compat::InferenceGuard g;
  for (int64_t hw : {16, 12, 16, 33}) {  // a new shape, then a cached one again
    auto x = compat::to_channels_last(torch::randn({1, 8, hw, hw}));
    CHECK(max_abs(c(x) - reference(x, *c->conv, act)) < 1e-4);
  }
  auto x = compat::to_channels_last(torch::randn({1, 8, 16, 16}));
  const auto before = c(x);
  c->conv->weight.mul_(-0.5);  // in place: same storage, new version
  const auto after = c(x);
  CHECK(max_abs(after - reference(x, *c->conv, act)) < 1e-4);
  CHECK(max_abs(after - before) > 1e-2);
  c->conv->bias.add_(0.5);  // the bias alone changes: the cached fp32 copy must follow
  CHECK(max_abs(c(x) - reference(x, *c->conv, act)) < 1e-4);
  CHECK(max_abs(c(x) - after) > 1e-2);
  const auto with_bias = c(x);
  // A clone gets its own weights and its own cache.
  auto copy = std::dynamic_pointer_cast<ConvImpl>(c->clone());
  REQUIRE(copy);
  copy->conv->weight.zero_();
  CHECK(max_abs(copy->forward(x) - reference(x, *copy->conv, act)) < 1e-4);
  CHECK(torch::equal(c(x), with_bias));
}

TEST_CASE("fused Yolo with the oneDNN path equals it without (tiny and full, fp32)", "[model][fused_conv]") {
  omnidist::setup_threads(0);
  FusedConvSwitch restore;
  torch::manual_seed(6);
  for (std::string cfg : {"yolov7-tiny.yaml", "yolov7.yaml"}) {
    INFO(cfg);
    Yolo m(YoloOptions(cfg_path(cfg)).nc(2).camera_height(true));
    m->eval();
    m->fuse();
    compat::module_to_channels_last(*m);
    auto x = compat::to_channels_last(torch::rand({1, 3, 64, 96}));
    compat::InferenceGuard g;
    set_fused_conv_enabled(true);
    auto a = m->forward(x);
    set_fused_conv_enabled(false);
    auto b = m->forward(x);
    for (std::size_t l = 0; l < a.levels.size(); ++l)
      CHECK(max_abs(a.levels[l] - b.levels[l]) <= 1e-4 * (1 + max_abs(b.levels[l])));
    CHECK(max_abs(a.height_m - b.height_m) <= 1e-4 * (1 + max_abs(b.height_m)));
  }
}
