// int8 inference (model/quantization.hpp, int8_conv.hpp, int8_model.hpp):
// scales and codes against hand-computed ones, the clip methods on
// constructed histograms, one quantized convolution against the same
// convolution on the quantized values, calibration's determinism, a whole
// model against fp32, a calibration from another model refused, and the
// fallback when the CPU has no int8 kernels.
#include "model_test_util.hpp"

#include <algorithm>
#include <cmath>

#include "omnidist/core/error.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/model/int8_model.hpp"
#include "omnidist/model/modules.hpp"
#include "omnidist/model/precision.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "test_support.hpp"

using namespace omnidist::model;
using omnidist::test::cfg_path;
using omnidist::test::fused_conv;

namespace {
double max_abs(const torch::Tensor& t) { return t.abs().max().item<double>(); }

struct Int8Switch {  // restores the process-wide switch
  ~Int8Switch() { set_int8_enabled(true); }
};

// fake_quant(t, s) = s · clamp(round(t / s), -128, 127), `s` broadcast.
torch::Tensor fake_quant(const torch::Tensor& t, const torch::Tensor& s) {
  return (t / s).round().clamp(-128, 127) * s;
}
}  // namespace

TEST_CASE("int8 scales and codes by hand", "[model][int8]") {
  CHECK(symmetric_scale(12.7f) == Approx(0.1f));
  CHECK(symmetric_scale(0.f) == 1.f);
  CHECK(symmetric_scale(std::nanf("")) == 1.f);
  CHECK(quantize_value(0.25f, 0.1f) == 2);   // 2.5 → 2: half to even
  CHECK(quantize_value(0.35f, 0.1f) == 4);   // 3.5 → 4
  CHECK(quantize_value(-0.26f, 0.1f) == -3);
  CHECK(quantize_value(20.f, 0.1f) == 127);  // saturates
  CHECK(quantize_value(-20.f, 0.1f) == -128);
  CHECK(dequantize_value(int8_t(-7), 0.5f) == -3.5f);
  const float w[] = {0.5f, -1.27f, 0.f, 0.f, 2.54f, -0.1f};
  const auto s = per_channel_scales(w, 2, 3);
  REQUIRE(s.size() == 2);
  CHECK(s[0] == Approx(0.01f));
  CHECK(s[1] == Approx(0.02f));
  // Round trip: every value within half a step.
  for (float x = -1.27f; x <= 1.27f; x += 0.013f)
    CHECK(std::fabs(dequantize_value(quantize_value(x, 0.01f), 0.01f) - x) <= 0.005f + 1e-6f);
}

TEST_CASE("int8 clip methods on constructed histograms", "[model][int8]") {
  CHECK(parse_clip_method("mse") == ClipMethod::kMse);
  CHECK_THROWS_AS(parse_clip_method("entropy"), omnidist::ConfigError);
  // 1000 values spread evenly over [0, 1): percentile 90 ends at the 900th.
  AbsHistogram u(1.f, 1000);
  std::vector<float> v;
  for (int i = 0; i < 1000; ++i) v.push_back((i + 0.5f) / 1000.f);
  u.add(v.data(), int64_t(v.size()));
  CHECK(u.total() == 1000);
  CHECK(choose_clip(u, ClipMethod::kMax) == 1.f);
  CHECK(choose_clip(u, ClipMethod::kPercentile, 90) == Approx(0.9f).epsilon(1e-4));
  CHECK(choose_clip(u, ClipMethod::kPercentile, 100) == Approx(1.f));
  // Uniform data: clipping costs more than it saves, mse keeps (nearly) all.
  CHECK(choose_clip(u, ClipMethod::kMse) >= 0.95f);
  // |x| exponential (Laplace inputs, b = 1), 100000 quantiles: max 12.2. The
  // least-squares clip of an 8-bit Laplace grid is near 9.9 b (Banner et al.,
  // "Post training 4-bit quantization", table of optimal clips); a lone far
  // outlier, in contrast, costs more clipped than kept.
  const int n = 100000;
  std::vector<float> e(n);
  for (int i = 0; i < n; ++i) e[i] = -std::log(1.f - (float(i) + 0.5f) / float(n));
  const float mx = *std::max_element(e.begin(), e.end());
  AbsHistogram lap(mx, 2048);
  lap.add(e.data(), n);
  CHECK(choose_clip(lap, ClipMethod::kMax) == mx);
  const float c = choose_clip(lap, ClipMethod::kMse);
  CHECK(c > 8.5f);
  CHECK(c < 11.f);
  CHECK(choose_clip(lap, ClipMethod::kPercentile, 99.9) == Approx(-std::log(1e-3f)).epsilon(0.01));
  AbsHistogram o(100.f, 2048);
  std::vector<float> w(10000, 1.f);
  w.push_back(100.f);
  o.add(w.data(), int64_t(w.size()));
  CHECK(choose_clip(o, ClipMethod::kMse) > 90.f);
}

TEST_CASE("int8 conv equals the convolution of the quantized values", "[model][int8]") {
  if (!int8_available()) OD_SKIP_CPU("no oneDNN int8 kernels: " + int8_unavailable_reason());
  omnidist::setup_threads(0);
  torch::manual_seed(11);
  for (const auto& act : {Activation::silu(), Activation::leaky(0.1), Activation::identity()})
    for (int64_t k : {1, 3})
      for (int64_t s : {1, 2}) {
        INFO(act.str() << " k" << k << " s" << s);
        auto c = fused_conv(16, 24, k, s, act);
        auto x = compat::to_channels_last(torch::randn({2, 16, 19, 21}));
        const float xs = symmetric_scale(x.abs().max().item<float>());
        Int8ConvCache cache;
        cache.set_input_scale(xs);
        compat::InferenceGuard g;
        auto y = cache.try_forward(x, *c->conv, act);
        REQUIRE(y.defined());
        const auto ws = torch::tensor(Int8ConvCache::weight_scales(*c->conv)).reshape({-1, 1, 1, 1});
        const auto& w = c->conv->weight;
        const auto pad = compat::conv_padding(c->conv->options);
        auto xq = fake_quant(x, torch::tensor(xs));
        auto ref = act(torch::conv2d(xq, fake_quant(w, ws), c->conv->bias, {s, s}, pad));
        auto fp32 = act(torch::conv2d(x, w, c->conv->bias, {s, s}, pad));
        // oneDNN may hold s8×s8 weights at 7 bits on CPUs without VNNI (its
        // guard against 16-bit saturation): then each weight may be off by one
        // more step. Bound: Σ|x_q| · (weight step) over the receptive field.
        auto bound = torch::conv2d(xq.abs(), torch::ones_like(w) * ws, {}, {s, s}, pad) + 1e-4;
        CHECK(((y - ref).abs() <= bound).all().item<bool>());
        // One quantization step of the input and weights: the fp32 result
        // within what rounding both can move it.
        auto step_bound = torch::conv2d(torch::ones_like(x) * xs / 2, w.abs(), {}, {s, s}, pad) +
                          torch::conv2d(x.abs(), torch::ones_like(w) * ws * 1.5, {}, {s, s}, pad) + 1e-4;
        CHECK(((y - fp32).abs() <= step_bound).all().item<bool>());
        CHECK(max_abs(y - fp32) < 0.05 * max_abs(fp32));
      }
}

TEST_CASE("int8 calibration is deterministic and a tiny model stays near fp32", "[model][int8]") {
  if (!int8_available()) OD_SKIP_CPU("no oneDNN int8 kernels: " + int8_unavailable_reason());
  omnidist::setup_threads(0);
  torch::manual_seed(5);
  Yolo m(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(2));
  m->eval();
  m->fuse();
  compat::module_to_channels_last(*m);
  std::vector<torch::Tensor> imgs = {torch::rand({1, 3, 64, 64}), torch::rand({2, 3, 64, 64})};
  const auto a = calibrate_int8(*m, imgs, {ClipMethod::kMse, 99.99, 2});
  const auto b = calibrate_int8(*m, imgs, {ClipMethod::kMse, 99.99, 2});
  CHECK(a.input_scales == b.input_scales);
  CHECK(a.images == 3);
  const auto sites = int8_sites(*m, 2);
  CHECK(a.input_scales.size() == sites.size());
  CHECK(sites.front().layer == 2);  // the stem (layers 0, 1) stays fp32
  // The default keeps layer 0 only (it sees the raw image).
  CHECK(Int8CalibrationOptions{}.fp32_stem == 1);
  CHECK(int8_sites(*m, 1).front().layer == 1);
  CHECK(int8_sites(*m, 1).size() == sites.size() + 1);  // yolov7-tiny's layer 1 is one Conv
  // The JSON round trip keeps every scale.
  const auto back = Int8Calibration::from_json(a.to_json(), "cal.json");
  CHECK(back.input_scales == a.input_scales);
  CHECK(back.fp32_stem == 2);

  auto x = compat::to_channels_last(torch::rand({1, 3, 64, 64}));
  compat::InferenceGuard g;
  auto ref = m->forward(x);
  apply_int8(*m, a, "cal.json");
  CHECK(int8_site_count(*m) == int(sites.size()));
  CHECK(inference_precision_name(*m) == "int8");
  auto q = m->forward(x);
  for (std::size_t l = 0; l < ref.levels.size(); ++l) {
    INFO("level " << l);
    CHECK(max_abs(q.levels[l] - ref.levels[l]) <= 0.1 * (1 + max_abs(ref.levels[l])));
    CHECK(max_abs(q.levels[l] - ref.levels[l]) > 0);  // int8 really ran
  }
  clear_int8(*m);
  CHECK(inference_precision_name(*m) == "fp32");
  auto back_fp32 = m->forward(x);
  CHECK(max_abs(back_fp32.levels[0] - ref.levels[0]) == 0);
}

TEST_CASE("int8 calibration of another model is refused, naming the file", "[model][int8]") {
  Yolo m(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(2));
  m->eval();
  m->fuse();
  Int8Calibration c;
  c.fp32_stem = 2;
  for (const auto& s : int8_sites(*m, 2)) c.input_scales[s.name] = 0.01f;
  c.input_scales.erase(c.input_scales.begin());
  CHECK_THROWS_WITH(apply_int8(*m, c, "other.ckpt"), Catch::Contains("other.ckpt") && Catch::Contains("no scale for"));
  c.input_scales["model.999"] = 0.1f;
  for (const auto& s : int8_sites(*m, 2)) c.input_scales[s.name] = 0.01f;
  CHECK_THROWS_WITH(apply_int8(*m, c, "other.ckpt"), Catch::Contains("model.999"));
  CHECK_THROWS_AS(Int8Calibration::from_json(R"({"format": "other"})", "x.json"), omnidist::InputError);
  CHECK_THROWS_WITH(Int8Calibration::from_json(
                        R"({"format":"omnidist-int8-v1","method":"mse","percentile":99,"images":1,"fp32_stem":2,)"
                        R"("input_scales":{"model.2":-1}})",
                        "x.json"),
                    Catch::Contains("model.2"));
}

TEST_CASE("int8 falls back to fp32 where the CPU has no int8 kernels", "[model][int8][precision]") {
  Int8Switch restore;
  // The precision choice with made-up machine facts.
  PrecisionTarget t;
  t.cpu_int8 = false;
  t.int8_reason = "oneDNN has no fast int8 convolution for this CPU";
  auto c = resolve_precision("int8", t);
  CHECK(c.precision == Precision::kFP32);
  CHECK_THAT(c.reason, Catch::Contains("int8 requested") && Catch::Contains("running fp32"));
  t.cpu_int8 = true;
  CHECK(resolve_precision("int8", t).precision == Precision::kINT8);
  t.cuda = true;
  CHECK_THROWS_WITH(resolve_precision("int8", t), Catch::Contains("TensorRT"));
  // The switch simulates such a CPU: a model set to int8 then computes fp32 exactly.
  omnidist::setup_threads(0);
  torch::manual_seed(2);
  auto conv = fused_conv(8, 8, 3, 1, Activation::silu());
  auto x = compat::to_channels_last(torch::randn({1, 8, 12, 12}));
  conv->int8().cache.set_input_scale(symmetric_scale(x.abs().max().item<float>()));
  set_int8_enabled(false);
  CHECK_FALSE(int8_available());
  CHECK_THAT(int8_unavailable_reason(), Catch::Contains("OMNIDIST_INT8=0"));
  compat::InferenceGuard g;
  auto y = conv->forward(x);
  set_int8_enabled(true);
  auto fp32 = torch::silu(torch::conv2d(x, conv->conv->weight, conv->conv->bias, 1, 1));
  CHECK(max_abs(y - fp32) <= 1e-4 * (1 + max_abs(fp32)));
}
