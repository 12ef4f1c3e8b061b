// Precision: `auto` resolution (with a simulated CPU without bf16), the bf16
// model cast and autocast against fp32 on random weights, fp16 loss scaling.
#include "model_test_util.hpp"
#include "bf16_tolerance.hpp"

#include <dlfcn.h>

#include <cstdlib>

#include "omnidist/core/runtime.hpp"
#include "omnidist/model/device_precision.hpp"
#include "omnidist/model/precision.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "omnidist/model/yolo.hpp"

using namespace omnidist::model;

namespace {
struct EnvVar {  // sets an environment variable for one scope
  EnvVar(const char* k, const char* v) : key(k) {
    if (const char* old = std::getenv(k)) prev = old, had = true;
    setenv(k, v, 1);
  }
  ~EnvVar() { had ? setenv(key, prev.c_str(), 1) : unsetenv(key); }
  const char* key;
  std::string prev;
  bool had = false;
};
double max_abs_diff(const torch::Tensor& a, const torch::Tensor& b) { return (a - b).abs().max().item<double>(); }
}  // namespace

TEST_CASE("precision names parse and print", "[model][precision]") {
  CHECK(parse_precision("fp32") == Precision::kFP32);
  CHECK(parse_precision("bfloat16") == Precision::kBF16);
  CHECK(parse_precision("fp16") == Precision::kFP16);
  CHECK(std::string(precision_name(Precision::kBF16)) == "bf16");
  CHECK(parse_precision("int8") == Precision::kINT8);
  CHECK(std::string(precision_name(Precision::kINT8)) == "int8");
  CHECK_THROWS_WITH(parse_precision("int4"), Catch::Contains("unknown precision"));
  CHECK(split_precisions("fp32,bf16") == std::vector<std::string>{"fp32", "bf16"});
  CHECK(split_precisions("both") == std::vector<std::string>{"fp32", "bf16"});
}

TEST_CASE("auto picks bf16 only where the hardware has it natively", "[model][precision]") {
  PrecisionTarget cpu;
  cpu.cpu.avx512_bf16 = true;
  cpu.cpu.onednn_isa = "avx512_core_bf16";
  auto c = resolve_precision("auto", cpu);
  CHECK(c.precision == Precision::kBF16);
  CHECK_THAT(c.reason, Catch::Contains("AVX512-BF16") && Catch::Contains("avx512_core_bf16"));

  PrecisionTarget old_cpu;  // e.g. AVX2 or AVX512 without BF16
  old_cpu.cpu.onednn_isa = "avx2";
  c = resolve_precision("auto", old_cpu);
  CHECK(c.precision == Precision::kFP32);
  CHECK_THAT(c.reason, Catch::Contains("no native bf16"));
  // Asked for explicitly it is honoured, with a warning in the reason.
  c = resolve_precision("bf16", old_cpu);
  CHECK(c.precision == Precision::kBF16);
  CHECK_THAT(c.reason, Catch::Contains("emulated"));
  CHECK_THROWS_WITH(resolve_precision("fp16", cpu), Catch::Contains("CUDA only"));

  PrecisionTarget gpu;
  gpu.cuda = true;
  gpu.cuda_bf16 = true;
  CHECK(resolve_precision("auto", gpu).precision == Precision::kBF16);
  gpu.cuda_bf16 = false;
  CHECK(resolve_precision("auto", gpu).precision == Precision::kFP32);
  CHECK(resolve_precision("fp16", gpu).precision == Precision::kFP16);
}

TEST_CASE("OMNIDIST_CPU_BF16=0 simulates a CPU without bf16: auto resolves to fp32", "[model][precision]") {
  {
    EnvVar off("OMNIDIST_CPU_BF16", "0");
    CHECK_FALSE(detect_cpu_bf16().native());
    CHECK(choose_precision("auto", torch::kCPU) == Precision::kFP32);
  }
  {
    EnvVar on("OMNIDIST_CPU_BF16", "1");
    CHECK(detect_cpu_bf16().native());
    CHECK(choose_precision("auto", torch::kCPU) == Precision::kBF16);
  }
  // Where LibTorch loads oneDNN as a shared library (Debian's libdnnl.so.2),
  // it reports its ISA; a wheel's LibTorch links it statically, hidden.
  if (void* h = ::dlopen("libdnnl.so.2", RTLD_NOW | RTLD_NOLOAD)) {
    CHECK_FALSE(detect_cpu_bf16().onednn_isa.empty());
    ::dlclose(h);
  }
}

TEST_CASE("where oneDNN is capped below bf16 while LibTorch sends bf16 to it, LibTorch's own kernels run bf16",
          "[model][precision]") {
  // LibTorch routes a bf16 convolution to oneDNN on CPUID AVX512BW/VL/DQ;
  // oneDNN has bf16 convolutions from avx512_core on (emulated there).
  CHECK(aten_bf16_needs_native_kernels(true, "avx2"));
  CHECK(aten_bf16_needs_native_kernels(true, "avx2_vnni"));
  CHECK(aten_bf16_needs_native_kernels(true, "sse41"));
  CHECK_FALSE(aten_bf16_needs_native_kernels(true, "avx512_core"));
  CHECK_FALSE(aten_bf16_needs_native_kernels(true, "avx512_core_bf16"));
  CHECK_FALSE(aten_bf16_needs_native_kernels(true, ""));       // a static oneDNN: not known
  CHECK_FALSE(aten_bf16_needs_native_kernels(false, "avx2"));  // AVX2 CPU: LibTorch keeps bf16 to itself
  // A capped oneDNN is no native bf16 for `auto`, whatever CPUID says.
  PrecisionTarget capped;
  capped.cpu.avx512_bf16 = true;
  capped.cpu.onednn_isa = "avx2";
  auto c = resolve_precision("auto", capped);
  CHECK(c.precision == Precision::kFP32);
  CHECK_THAT(c.reason, Catch::Contains("ONEDNN_MAX_CPU_ISA"));
  // Whatever this process's CPU and oneDNN cap: a bf16 convolution runs and
  // agrees with fp32 to bf16's rounding (8 bits of mantissa, 27 products).
  omnidist::setup_threads(0);
  ensure_cpu_bf16_kernels();
  torch::manual_seed(3);
  auto x = torch::rand({1, 3, 16, 16}), w = torch::randn({4, 3, 3, 3});
  auto ref = torch::conv2d(x, w);
  auto low = torch::conv2d(x.to(torch::kBFloat16), w.to(torch::kBFloat16)).to(torch::kFloat);
  CHECK(max_abs_diff(ref, low) < 0.02 * ref.abs().max().item<double>() + 0.02);
}

namespace {
// Random-weight yolov7-tiny with BN statistics that are not the identity.
Yolo random_tiny() {
  torch::manual_seed(0);
  Yolo m(YoloOptions(omnidist::test::cfg_path("yolov7-tiny.yaml")).nc(2));
  torch::NoGradGuard ng;
  for (auto& kv : m->named_buffers())
    if (kv.key().find("running_var") != std::string::npos) kv.value().uniform_(0.5, 1.5);
  m->eval();
  return m;
}
double max_abs(const torch::Tensor& t) { return t.abs().max().item<double>(); }
}  // namespace

TEST_CASE("bf16 inference (model cast, fused, channels-last) stays within tolerance of fp32", "[model][precision]") {
  omnidist::setup_threads(0);
  auto ref = random_tiny();
  ref->fuse();
  compat::module_to_channels_last(*ref);
  auto low = ref->clone();
  auto m = std::dynamic_pointer_cast<YoloImpl>(low);
  set_compute_dtype(*m, torch::kBFloat16);  // the default: a 2-layer fp32 stem
  CHECK(compute_dtype(*m) == torch::kBFloat16);
  for (int i = 0; i < 4; ++i) {
    INFO("layer " << i);
    CHECK(m->model->ptr(i)->parameters().front().scalar_type() ==
          (i < kDefaultFp32StemLayers ? torch::kFloat : torch::kBFloat16));
  }
  CHECK(m->detect()->anchor_grid.scalar_type() == torch::kFloat);  // anchors stay exact
  // So do the output convolutions, bit for bit (never rounded through bf16).
  const auto rp = ref->detect()->parameters(), lp = m->detect()->parameters();
  REQUIRE(rp.size() == lp.size());
  for (size_t i = 0; i < rp.size(); ++i) {
    CHECK(lp[i].scalar_type() == torch::kFloat);
    CHECK(torch::equal(rp[i], lp[i]));
  }
  torch::manual_seed(1);
  auto x = compat::to_channels_last(torch::rand({2, 3, 96, 96}));
  compat::InferenceGuard g;
  auto a = ref->forward(x), b = m->forward(x);
  REQUIRE(b.decoded.scalar_type() == torch::kFloat);
  REQUIRE(b.levels[0].scalar_type() == torch::kFloat);
  for (std::size_t l = 0; l < a.levels.size(); ++l) {
    // Logits: bf16 keeps 8 bits of mantissa (0.4 %); through ~60 layers the
    // error stays below 3 % of the level's range.
    const double range = max_abs(a.levels[l]);
    CHECK(max_abs(a.levels[l] - b.levels[l]) <= 0.03 * range);
  }
  // Decoded: box centres within 0.5 px, probabilities within 0.02, distances
  // within 2 % of d_max.
  CHECK(max_abs(a.decoded.narrow(-1, 0, 2) - b.decoded.narrow(-1, 0, 2)) < 0.5);
  CHECK(max_abs(a.decoded.narrow(-1, 4, 3) - b.decoded.narrow(-1, 4, 3)) < 0.02);
  CHECK(max_abs(a.decoded.narrow(-1, 7, 1) - b.decoded.narrow(-1, 7, 1)) < 0.02 * m->options().distance_head().d_max());
}

TEST_CASE("bf16 autocast on fp32 weights (the training path) stays within tolerance of fp32", "[model][precision]") {
  omnidist::setup_threads(0);
  // Eval-mode BN (random running statistics): train-mode batch statistics of
  // a random network on a tiny batch amplify any rounding without bound, so
  // the training step itself is checked end to end in tests/engine.
  auto m = random_tiny();
  torch::manual_seed(2);
  auto x = torch::rand({2, 3, 96, 96});
  auto a = m->forward(x);
  ensure_cpu_bf16_kernels();  // as the trainer's choose_precision does before autocast
  ModelOutput b;
  {
    compat::AutocastGuard ac(true, at::kCPU, at::kBFloat16);
    b = m->forward(x);
  }
  CHECK(m->parameters().front().scalar_type() == torch::kFloat);
  for (std::size_t l = 0; l < a.levels.size(); ++l) {
    REQUIRE(b.levels[l].scalar_type() == torch::kFloat);
    CHECK(max_abs(a.levels[l].detach() - b.levels[l].detach()) <= 0.03 * max_abs(a.levels[l].detach()));
  }
  // Gradients arrive in fp32 on the fp32 weights and agree with fp32's.
  auto loss_of = [](const ModelOutput& o) {
    auto s = torch::zeros({});
    for (auto& l : o.levels) s = s + l.square().mean();
    return s;
  };
  auto w = m->parameters().front();
  loss_of(a).backward();
  auto ga = w.grad().clone();
  w.mutable_grad() = torch::Tensor();
  loss_of(b).backward();
  REQUIRE(w.grad().scalar_type() == torch::kFloat);
  // The first layer's gradient has come back through every layer.
  const double tol = omnidist::test::bf16_training_tolerance(omnidist::test::conv_layers(*m));
  const double rel = omnidist::test::relative_l2(w.grad(), ga);
  INFO("relative L2 difference of the first layer's gradient: " << rel << ", tolerance " << tol);
  CHECK(rel <= tol);
}

TEST_CASE("bf16 inference with an fp32 stem: layers, boundary casts, the way back", "[model][precision]") {
  omnidist::setup_threads(0);
  for (std::string cfg : {"yolov7-tiny.yaml", "yolov7.yaml"}) {
    INFO(cfg);
    torch::manual_seed(7);
    Yolo ref(YoloOptions(omnidist::test::cfg_path(cfg)).nc(2).camera_height(true));
    {
      // He-normal weights keep the activations' scale through the depth
      // (LibTorch's default init shrinks them until the logits are the biases).
      torch::NoGradGuard ng;
      for (auto& p : ref->named_parameters())
        if (p.key().find("conv.weight") != std::string::npos && p.value().dim() == 4)
          p.value().normal_(0, std::sqrt(2.0 / double(p.value()[0].numel())));
    }
    ref->eval();
    ref->fuse();
    compat::module_to_channels_last(*ref);
    auto all_low = std::dynamic_pointer_cast<YoloImpl>(ref->clone());
    auto stem = std::dynamic_pointer_cast<YoloImpl>(ref->clone());
    set_compute_dtype(*all_low, torch::kBFloat16, 0);
    set_compute_dtype(*stem, torch::kBFloat16, 2);
    CHECK(all_low->model->ptr(0)->parameters().front().scalar_type() == torch::kBFloat16);
    CHECK(stem->model->ptr(1)->parameters().front().scalar_type() == torch::kFloat);
    CHECK(stem->model->ptr(2)->parameters().front().scalar_type() == torch::kBFloat16);
    CHECK(compute_dtype(*all_low) == torch::kBFloat16);
    CHECK(compute_dtype(*stem) == torch::kBFloat16);
    auto x = compat::to_channels_last(torch::rand({1, 3, 64, 64}));
    compat::InferenceGuard g;
    auto a = ref->forward(x), b = all_low->forward(x), c = stem->forward(x);
    double err_all = 0, err_stem = 0;
    for (std::size_t l = 0; l < a.levels.size(); ++l) {
      REQUIRE(c.levels[l].scalar_type() == torch::kFloat);
      const double scale = a.levels[l].std().item<double>();
      err_all = std::max(err_all, max_abs(a.levels[l] - b.levels[l]) / scale);
      err_stem = std::max(err_stem, max_abs(a.levels[l] - c.levels[l]) / scale);
    }
    INFO("max |Δlogit| / std: all bf16 " << err_all << ", fp32 stem " << err_stem);
    CHECK(err_all < 0.1);
    CHECK(err_stem < 0.1);
    // A "stem" that is the whole body computes in fp32: no parameter and no
    // activation changes dtype, so the same fp32 kernels run on the same
    // bytes and the outputs are the reference's, bit for bit.
    auto whole = std::dynamic_pointer_cast<YoloImpl>(ref->clone());
    set_compute_dtype(*whole, torch::kBFloat16, int(whole->layers().size()));
    for (const auto& p : whole->parameters()) CHECK(p.scalar_type() == torch::kFloat);
    auto d = whole->forward(x);
    for (std::size_t l = 0; l < a.levels.size(); ++l) CHECK(torch::equal(a.levels[l], d.levels[l]));
    CHECK(torch::equal(a.height_logit, d.height_logit));
    // Back to fp32: every parameter is fp32 again and holds the value it had
    // in bf16. The cast keeps no fp32 copy, so the body's weights stay rounded
    // to bf16's 8 bits while the stem and the output layers (never cast) are
    // the reference's: the outputs are, bit for bit, those of the reference
    // with its body's weights rounded through bf16.
    std::vector<std::string> rounded_names;  // what the bf16 cast rounded
    for (const auto& p : stem->named_parameters())
      if (p.value().scalar_type() == torch::kBFloat16) rounded_names.push_back(p.key());
    for (const auto& b : stem->named_buffers())
      if (b.value().scalar_type() == torch::kBFloat16) rounded_names.push_back(b.key());
    CHECK_FALSE(rounded_names.empty());
    auto was_rounded = [&](const std::string& k) {
      for (const auto& n : rounded_names)
        if (n == k) return true;
      return false;
    };
    set_compute_dtype(*stem, torch::kFloat);
    for (const auto& p : stem->parameters()) CHECK(p.scalar_type() == torch::kFloat);
    auto rounded = std::dynamic_pointer_cast<YoloImpl>(ref->clone());
    for (auto& p : rounded->named_parameters())
      if (was_rounded(p.key())) p.value().copy_(p.value().to(torch::kBFloat16).to(torch::kFloat));
    for (auto& b : rounded->named_buffers())
      if (was_rounded(b.key())) b.value().copy_(b.value().to(torch::kBFloat16).to(torch::kFloat));
    const auto back_params = stem->named_parameters();
    for (const auto& p : rounded->named_parameters()) CHECK(torch::equal(back_params[p.key()], p.value()));
    auto e = stem->forward(x), f = rounded->forward(x);
    for (std::size_t l = 0; l < a.levels.size(); ++l) CHECK(torch::equal(e.levels[l], f.levels[l]));
    CHECK(torch::equal(e.height_logit, f.height_logit));
  }
}
