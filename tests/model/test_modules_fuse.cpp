// Every module's output shape; fused vs unfused equality; clone().
#include "model_test_util.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "omnidist/model/yolo.hpp"

using namespace omnidist::model;
using omnidist::test::cfg_path;

namespace {
// Non-trivial BN statistics and affine terms so that folding is really tested.
void randomize_bn(torch::nn::Module& m) {
  torch::NoGradGuard ng;
  for (auto& kv : m.named_modules()) {
    if (auto* bn = kv.value()->as<torch::nn::BatchNorm2dImpl>()) {
      bn->running_mean.uniform_(-0.5, 0.5);
      bn->running_var.uniform_(0.5, 2.0);
      bn->weight.uniform_(0.5, 1.5);
      bn->bias.uniform_(-0.3, 0.3);
    }
  }
}
torch::Tensor max_rel_diff(const torch::Tensor& a, const torch::Tensor& b) {
  return ((a - b).abs() / (b.abs() + 1e-3)).max();
}
}  // namespace

TEST_CASE("module output shapes", "[model][modules]") {
  torch::manual_seed(0);
  auto x = torch::randn({2, 8, 16, 16});
  CHECK(Conv(ConvOptions(8, 12, 3, 2))(x).sizes() == torch::IntArrayRef({2, 12, 8, 8}));
  CHECK(Conv(ConvOptions(8, 4, 1, 1).act(Activation::leaky(0.1)))(x).sizes() == torch::IntArrayRef({2, 4, 16, 16}));
  CHECK(Concat(1)->forward({x, x.narrow(1, 0, 3)}).sizes() == torch::IntArrayRef({2, 11, 16, 16}));
  CHECK(MP()(x).sizes() == torch::IntArrayRef({2, 8, 8, 8}));
  CHECK(SP(5)(x).sizes() == torch::IntArrayRef({2, 8, 16, 16}));
  CHECK(SP(13)(x).sizes() == torch::IntArrayRef({2, 8, 16, 16}));
  CHECK(Upsample(2)(x).sizes() == torch::IntArrayRef({2, 8, 32, 32}));
  CHECK(SPPCSPC(SPPCSPCOptions(8, 16))(x).sizes() == torch::IntArrayRef({2, 16, 16, 16}));
  CHECK(RepConv(RepConvOptions(8, 16, 3, 1))(x).sizes() == torch::IntArrayRef({2, 16, 16, 16}));
  CHECK(RepConv(RepConvOptions(8, 8, 3, 2))(x).sizes() == torch::IntArrayRef({2, 8, 8, 8}));
  CHECK(ImplicitA(8)(x).sizes() == x.sizes());
  CHECK(ImplicitM(8)(x).sizes() == x.sizes());
  for (bool imp : {false, true}) {
    Detect d(DetectOptions(3, {{10, 13, 16, 30}, {30, 61, 62, 45}}, {8, 16}).strides({8, 16}).extras(1).implicit(imp));
    auto lv = d->forward({torch::randn({2, 8, 8, 8}), torch::randn({2, 16, 4, 4})});
    CHECK(lv[0].sizes() == torch::IntArrayRef({2, 2, 8, 8, 9}));
    CHECK(lv[1].sizes() == torch::IntArrayRef({2, 2, 4, 4, 9}));
    CHECK(d->decode(lv).sizes() == torch::IntArrayRef({2, 2 * (64 + 16), 9}));
  }
  CHECK(Activation::parse("nn.LeakyReLU(0.1)").kind == Activation::kLeakyReLU);
  CHECK(Activation::parse("nn.LeakyReLU(0.1)").slope == Approx(0.1));
  CHECK(Activation::parse("False").kind == Activation::kIdentity);
  CHECK_THROWS(Activation::parse("nn.GELU()"));
}

TEST_CASE("Conv, RepConv (with identity) and IDetect fold exactly", "[model][fuse]") {
  torch::manual_seed(1);
  auto x = torch::randn({1, 8, 12, 12});
  {
    Conv c(ConvOptions(8, 8, 3, 1));
    randomize_bn(*c);
    c->eval();
    auto y0 = c(x);
    c->fuse();
    CHECK(c->fused());
    CHECK_FALSE(c->named_parameters().contains("bn.weight"));
    CHECK(c->named_parameters().contains("conv.bias"));
    CHECK(torch::allclose(c(x), y0, 1e-4, 1e-5));
  }
  for (int64_t s : {1, 2}) {
    RepConv r(RepConvOptions(8, 8, 3, s));  // c1 == c2, s == 1: identity branch present
    CHECK(r->rbr_identity.is_empty() == (s != 1));
    randomize_bn(*r);
    r->eval();
    auto y0 = r(x);
    r->fuse();
    auto names = r->named_parameters();
    CHECK(names.contains("rbr_reparam.weight"));
    CHECK(names.contains("rbr_reparam.bias"));
    CHECK(names.size() == 2);
    CHECK(torch::allclose(r(x), y0, 1e-4, 1e-5));
  }
  {
    Detect d(DetectOptions(2, {{10, 13, 16, 30}}, {8}).strides({8}).extras(1).implicit(true));
    auto y0 = d->forward({x})[0];
    d->fuse();
    CHECK_FALSE(d->named_parameters().contains("ia.0.implicit"));
    CHECK(torch::allclose(d->forward({x})[0], y0, 1e-4, 1e-5));
  }
}

TEST_CASE("fused Yolo agrees with the unfused one (tiny and full)", "[model][fuse]") {
  torch::manual_seed(2);
  for (std::string cfg : {"yolov7-tiny.yaml", "yolov7.yaml"}) {
    INFO(cfg);
    Yolo m(YoloOptions(cfg_path(cfg)).nc(3).camera_height(true));
    randomize_bn(*m);
    m->eval();
    torch::NoGradGuard ng;
    auto x = torch::rand({2, 3, 64, 64});
    auto a = m->forward(x);
    const double g0 = m->gflops(640);
    m->fuse();
    CHECK(m->fused());
    auto b = m->forward(x);
    CHECK(max_rel_diff(b.decoded, a.decoded).item<float>() < 1e-3);
    for (int l = 0; l < 3; ++l) CHECK((b.levels[l] - a.levels[l]).abs().max().item<float>() < 1e-3);
    CHECK(torch::allclose(b.height_m, a.height_m, 1e-4, 1e-5));
    // Fusing removes work: RepConv's 1×1 branch, nothing else changes the conv count.
    CHECK(m->gflops(640) <= g0);
  }
}

TEST_CASE("clone() copies weights into an independent model", "[model][clone]") {
  Yolo m(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(2));
  auto c = std::dynamic_pointer_cast<YoloImpl>(m->clone());
  REQUIRE(c);
  auto pm = m->named_parameters(), pc = c->named_parameters();
  REQUIRE(pm.size() == pc.size());
  CHECK(torch::equal(pm["model.77.m.0.weight"], pc["model.77.m.0.weight"]));
  CHECK(pm["model.0.conv.weight"].data_ptr() != pc["model.0.conv.weight"].data_ptr());
  m->eval();
  c->eval();
  torch::NoGradGuard ng;
  auto x = torch::rand({1, 3, 64, 64});
  CHECK(torch::equal(m->forward(x).decoded, c->forward(x).decoded));
}

TEST_CASE("gflops counts convolutions analytically", "[model][flops]") {
  Yolo full(YoloOptions(cfg_path("deploy/yolov7.yaml")).nc(80).distance(false));
  // The official summary prints 106.5 (thop: convs plus BN); convs alone are close.
  CHECK(full->gflops(640) == Approx(105.0).margin(2.0));
  Yolo tiny(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(80).distance(false));
  CHECK(tiny->gflops(640) == Approx(13.2).margin(0.6));
  CHECK(tiny->gflops(320) == Approx(tiny->gflops(640) / 4).epsilon(1e-6));
}

TEST_CASE("separable and cascaded max pools give the official pools' values exactly", "[model][modules]") {
  torch::manual_seed(8);
  for (auto dtype : {torch::kFloat, torch::kBFloat16}) {
    for (int64_t k : {3, 5, 9, 13}) {
      INFO("k " << k << " dtype " << dtype);
      auto x = torch::randn({2, 6, 11, 17}).to(dtype);  // smaller than k along one side at k 13
      auto direct = torch::max_pool2d(x, {k, k}, {1, 1}, {k / 2, k / 2});
      torch::NoGradGuard ng;
      CHECK(torch::equal(same_max_pool(x, k), direct));
      CHECK(torch::equal(same_max_pool(compat::to_channels_last(x), k), direct));
      CHECK(torch::equal(SP(k)(x), direct));
    }
    // SPPCSPC: cascaded 5 → 9 → 13 without autograd, the official parallel pools with it.
    SPPCSPC m(SPPCSPCOptions(6, 8));
    randomize_bn(*m);
    m->eval();
    m->to(dtype);
    auto x = torch::randn({1, 6, 13, 15}).to(dtype);
    auto with_grad = m(x).detach();
    torch::NoGradGuard ng;
    CHECK(torch::equal(m(x), with_grad));
  }
}
