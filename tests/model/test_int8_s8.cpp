// int8 activations kept s8 between convolutions (model/int8_conv.hpp output
// scales, model/int8_model.hpp plan_int8_activations): a convolution's s8
// output against its fp32 output quantized, an s8 input against the same
// values in fp32, concatenation / max pooling / upsampling of s8 codes
// against the fp32 ops then quantization, the shared calibration scales,
// and a whole model against the same int8 model with fp32 activations.
#include "model_test_util.hpp"

#include "omnidist/core/runtime.hpp"
#include "omnidist/model/int8_model.hpp"
#include "omnidist/model/modules.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "test_support.hpp"

using namespace omnidist::model;
using omnidist::test::cfg_path;
using omnidist::test::fused_conv;

namespace {
double max_abs(const torch::Tensor& t) { return t.abs().max().item<double>(); }

torch::Tensor quantize(const torch::Tensor& x, float scale) {
  return at::quantize_per_tensor(x, scale, 0, at::kQInt8).contiguous(at::MemoryFormat::ChannelsLast);
}
torch::Tensor codes(const torch::Tensor& q) { return q.int_repr().to(torch::kInt); }
}  // namespace

TEST_CASE("int8 conv with an s8 output is its fp32 output requantised", "[model][int8]") {
  if (!int8_available()) OD_SKIP_CPU("no oneDNN int8 kernels: " + int8_unavailable_reason());
  omnidist::setup_threads(0);
  torch::manual_seed(21);
  for (const auto& act : {Activation::silu(), Activation::leaky(0.1), Activation::identity()})
    for (int64_t k : {1, 3})
      for (int64_t s : {1, 2}) {
        INFO(act.str() << " k" << k << " s" << s);
        auto c = fused_conv(16, 24, k, s, act);
        auto x = compat::to_channels_last(torch::randn({2, 16, 19, 21}));
        const float xs = symmetric_scale(x.abs().max().item<float>());
        compat::InferenceGuard g;
        Int8ConvCache f32_out;
        f32_out.set_input_scale(xs);
        const auto y = f32_out.try_forward(x, *c->conv, act);
        REQUIRE(y.defined());
        const float ys = symmetric_scale(0.8f * y.abs().max().item<float>());  // some codes saturate
        Int8ConvCache s8_out = f32_out;
        s8_out.set_output_scale(ys);
        const auto q = s8_out.try_forward(x, *c->conv, act);
        REQUIRE(q.defined());
        CHECK(q.scalar_type() == at::kQInt8);
        CHECK(q.q_scale() == Approx(ys));
        CHECK(q.is_contiguous(at::MemoryFormat::ChannelsLast));
        // The same codes as quantizing the fp32 output, but where a value
        // sits at a rounding boundary (the two round in another order).
        const auto want = (y / ys).round().clamp(-128, 127).to(torch::kInt);
        const auto diff = (codes(q) - want).abs();
        CHECK(diff.max().item<int>() <= 1);
        CHECK(diff.gt(0).to(torch::kFloat).mean().item<double>() < 0.01);
        // An s8 input with the cache's scale is read as it is: the codes of
        // the fp32 input give the same output.
        const auto from_s8 = f32_out.try_forward(quantize(x, xs), *c->conv, act);
        REQUIRE(from_s8.defined());
        CHECK(from_s8.scalar_type() == at::kFloat);
        CHECK(max_abs(from_s8 - y) <= 1e-4 * (1 + max_abs(y)));
        // Another scale is not this cache's input: not handled.
        CHECK_FALSE(f32_out.try_forward(quantize(x, xs * 2), *c->conv, act).defined());
      }
}

TEST_CASE("int8 conv slot keeps its kind of output where int8 does not run", "[model][int8]") {
  omnidist::setup_threads(0);
  torch::manual_seed(22);
  auto c = fused_conv(8, 8, 3, 1, Activation::silu());
  auto x = compat::to_channels_last(torch::randn({1, 8, 12, 12}));
  const float xs = symmetric_scale(x.abs().max().item<float>());
  const auto xq = quantize(x, xs).dequantize();
  const auto ref = torch::silu(torch::conv2d(xq, c->conv->weight, c->conv->bias, 1, 1));
  const float ys = symmetric_scale(ref.abs().max().item<float>());
  c->int8().cache.set_input_scale(xs);
  c->int8().cache.set_output_scale(ys);
  compat::InferenceGuard g;
  set_int8_enabled(false);  // as on a CPU without int8 kernels
  const auto y = c->forward(quantize(x, xs));
  set_int8_enabled(true);
  REQUIRE(y.scalar_type() == at::kQInt8);
  CHECK(y.q_scale() == Approx(ys));
  CHECK(max_abs(y.dequantize() - ref) <= 0.501 * ys + 1e-4 * max_abs(ref));  // half a step
}

TEST_CASE("s8 concatenation, max pooling and upsampling equal the fp32 ops then quantization", "[model][int8]") {
  torch::manual_seed(23);
  const float s = 0.02f;
  auto a = compat::to_channels_last(torch::randn({1, 8, 10, 12}));
  auto b = compat::to_channels_last(torch::randn({1, 16, 10, 12}) * 3);  // saturates in part
  compat::InferenceGuard g;
  Concat cat;
  const auto qc = cat->forward({quantize(a, s), quantize(b, s)});
  REQUIRE(qc.scalar_type() == at::kQInt8);
  CHECK(torch::equal(codes(qc), codes(quantize(cat->forward({a, b}), s))));
  MP mp;
  const auto qm = mp->forward(quantize(b, s));
  REQUIRE(qm.scalar_type() == at::kQInt8);
  CHECK(torch::equal(codes(qm), codes(quantize(mp->forward(b), s))));
  for (int64_t k : {5, 9, 13}) {
    INFO("SP " << k);
    SP sp(k);
    const auto qs = sp->forward(quantize(b, s));
    REQUIRE(qs.scalar_type() == at::kQInt8);
    CHECK(torch::equal(codes(qs), codes(quantize(sp->forward(b), s))));
  }
  Upsample up(2);
  const auto qu = up->forward(quantize(a, s));
  REQUIRE(qu.scalar_type() == at::kQInt8);
  CHECK(qu.size(2) == 20);
  CHECK(torch::equal(codes(qu), codes(quantize(up->forward(a), s))));
}

TEST_CASE("int8 model keeps activations s8 between convolutions", "[model][int8]") {
  if (!int8_available()) OD_SKIP_CPU("no oneDNN int8 kernels: " + int8_unavailable_reason());
  omnidist::setup_threads(0);
  torch::manual_seed(24);
  Yolo m(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(2).camera_height(true));
  m->eval();
  m->fuse();
  compat::module_to_channels_last(*m);
  std::vector<torch::Tensor> imgs = {torch::rand({2, 3, 64, 64})};
  const auto cal = calibrate_int8(*m, imgs, {ClipMethod::kMse, 99.99, 1});
  // Tensors joined by a concatenation share the scale: the four branches of
  // the first ELAN block (layers 2-5) are read by layers 3, 4, 5 and 7 (after
  // the concatenation, layer 6) -- one group.
  CHECK(cal.input_scales.at("model.4") == cal.input_scales.at("model.7"));
  CHECK(cal.input_scales.at("model.5") == cal.input_scales.at("model.7"));
  // The max pool passes codes on: layer 7's output is read through it.
  CHECK(cal.input_scales.at("model.9") == cal.input_scales.at("model.10"));
  auto x = compat::to_channels_last(torch::rand({1, 3, 64, 64}));
  compat::InferenceGuard g;
  apply_int8(*m, cal, "cal.json");
  const auto sites = int8_sites(*m, 1);
  auto site = [&](const std::string& name) -> Int8ConvCache& {
    for (auto& s : sites)
      if (s.name == name) return s.slot->cache;
    FAIL("no site " << name);
    throw;
  };
  CHECK(int8_s8_output_count(*m) > int(sites.size()) / 2);
  CHECK(site("model.2").output_scale() == cal.input_scales.at("model.7"));  // into the concatenation
  CHECK(site("model.7").output_scale() == cal.input_scales.at("model.9"));  // through the max pool
  CHECK(site("model.28").output_scale() == 0);  // the camera-height head reads it in fp32
  for (int d : m->layers()[m->layers().size() - 1].from) {  // Detect's inputs stay fp32
    INFO("Detect input " << d);
    if (m->layers()[d].kind == LayerInfo::kConv || m->layers()[d].kind == LayerInfo::kRepConv)
      CHECK(site("model." + std::to_string(d)).output_scale() == 0);
  }
  const auto s8 = m->forward(x);
  // The same int8 model with fp32 activations (each convolution's input
  // quantized from fp32, as the QDQ export describes it): s8 activations
  // change where a value is rounded, not the codes the convolutions see,
  // but a code off by one at a rounding boundary propagates.
  for (auto& s : sites) s.slot->cache.set_output_scale(0);
  const auto f32_act = m->forward(x);
  clear_int8(*m);
  const auto fp32 = m->forward(x);
  for (std::size_t l = 0; l < fp32.levels.size(); ++l) {
    INFO("level " << l);
    CHECK(max_abs(s8.levels[l] - f32_act.levels[l]) <= 0.02 * (1 + max_abs(f32_act.levels[l])));
    CHECK(max_abs(s8.levels[l] - fp32.levels[l]) <= 0.1 * (1 + max_abs(fp32.levels[l])));
  }
  CHECK(std::abs(s8.height_m.item<double>() - fp32.height_m.item<double>()) < 0.05 * (1 + fp32.height_m.abs().item<double>()));
}
