// Depth-Anything-V2: the official sizes and names, the position-embedding
// resampling, the heads, the state-dict loader, and the forward against an
// independent PyTorch implementation (tests/model/depth_anything_reference.py)
// with random weights saved as the official checkpoints are.
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "model_test_util.hpp"
#include "test_support.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/depth_anything.hpp"
#include "omnidist/model/device_precision.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "omnidist/model/weights_import.hpp"

using namespace omnidist::model;

namespace {

std::string tmp_dir(const std::string& name) {
  auto dir = std::filesystem::path(OMNIDIST_BINARY_DIR) / "test_tmp" / name;
  std::filesystem::create_directories(dir);
  return dir.string();
}

// The tiny model the reference script builds by default.
DepthAnythingOptions tiny(bool metric = false) {
  DepthAnythingOptions o;
  o.arch("custom").taps({0, 1, 2, 3}).metric(metric).max_depth(20);
  o.encoder(DinoV2Options().embed_dim(32).depth(4).num_heads(2));
  o.head(DptHeadOptions().in_channels(32).features(16).out_channels({8, 16, 32, 32}));
  return o;
}

bool have_python_torch() {
  return std::filesystem::exists("/usr/bin/python3") &&
         std::system("/usr/bin/python3 -c 'import torch' >/dev/null 2>&1") == 0;
}

}  // namespace

TEST_CASE("Depth-Anything-V2 vits: the official parameter count and names", "[model][depth_anything]") {
  DepthAnything m(DepthAnythingOptions::preset("vits"));
  CHECK(m->num_parameters() == 24785089);  // the official README's 24.8M, counted from its modules
  const StateDict sd = state_dict(*m);
  CHECK(sd.size() == 239);
  CHECK(sd.at("pretrained.pos_embed").sizes() == c10::IntArrayRef({1, 1370, 384}));
  CHECK(sd.at("pretrained.blocks.11.attn.qkv.weight").sizes() == c10::IntArrayRef({1152, 384}));
  CHECK(sd.at("pretrained.blocks.0.ls1.gamma").sizes() == c10::IntArrayRef({384}));
  CHECK(sd.at("depth_head.resize_layers.0.weight").sizes() == c10::IntArrayRef({48, 48, 4, 4}));
  CHECK(sd.at("depth_head.resize_layers.3.weight").sizes() == c10::IntArrayRef({384, 384, 3, 3}));
  CHECK(sd.at("depth_head.scratch.layer4_rn.weight").sizes() == c10::IntArrayRef({64, 384, 3, 3}));
  CHECK(sd.count("depth_head.scratch.layer1_rn.bias") == 0);
  CHECK(sd.at("depth_head.scratch.refinenet4.resConfUnit1.conv1.weight").sizes() == c10::IntArrayRef({64, 64, 3, 3}));
  CHECK(sd.at("depth_head.scratch.output_conv2.2.weight").sizes() == c10::IntArrayRef({1, 32, 1, 1}));
  CHECK(sd.count("depth_head.resize_layers.2.weight") == 0);
  // One full-size forward: the shape comes back at the input size.
  m->eval();
  torch::NoGradGuard ng;
  auto y = m->forward(torch::randn({1, 3, 518, 518}));
  CHECK(y.sizes() == c10::IntArrayRef({1, 518, 518}));
  CHECK((y >= 0).all().item<bool>());  // relative: ReLU output

  CHECK(DepthAnything(DepthAnythingOptions::preset("vitb"))->num_parameters() == 97470785);
  CHECK_THROWS_WITH(DepthAnythingOptions::preset("vitx", "eval.depth_model.arch"),
                    Catch::Contains("eval.depth_model.arch") && Catch::Contains("vits | vitb | vitl | vitg"));
}

TEST_CASE("DINOv2 position embedding: stored at its own grid, resampled elsewhere", "[model][depth_anything]") {
  DinoV2 vit(DinoV2Options().embed_dim(8).depth(1).num_heads(2));
  torch::NoGradGuard ng;
  // The grid it was made for (37 × 37, square): the parameter itself.
  CHECK(vit->position_embedding(37, 37, torch::kFloat).data_ptr() == vit->pos_embed.data_ptr());
  // Another grid: class token kept, patch part resampled to rows × cols.
  auto pe = vit->position_embedding(20, 30, torch::kFloat);
  CHECK(pe.sizes() == c10::IntArrayRef({1, 601, 8}));
  CHECK(torch::equal(pe[0][0], vit->pos_embed[0][0]));
  // Bicubic weights sum to one: a constant embedding stays constant, on any
  // grid, also on a non-square one that keeps 37 rows (resampled by 37.1/37).
  vit->pos_embed.fill_(0.25);
  for (auto [r, c] : {std::pair<int64_t, int64_t>{37, 49}, {5, 3}, {74, 74}}) {
    auto p = vit->position_embedding(r, c, torch::kFloat);
    CHECK(p.size(1) == 1 + r * c);
    CHECK((p - 0.25).abs().max().item<float>() < 1e-6f);
  }
  // A ramp along the rows, resampled at 37 → 37 rows with the offset: row i
  // samples source position (i + 0.5)·37/37.1 − 0.5, not i; its value is the
  // cubic convolution (A = −0.75) of the four rows around it, by hand.
  auto ramp = torch::arange(37, torch::kFloat).view({37, 1, 1}).expand({37, 37, 8}).reshape({1, 1369, 8});
  vit->pos_embed.slice(1, 1).copy_(ramp);
  auto p = vit->position_embedding(37, 40, torch::kFloat);
  auto kernel = [](double x) {
    const double A = -0.75;
    x = std::abs(x);
    return x <= 1 ? ((A + 2) * x - (A + 3)) * x * x + 1 : x < 2 ? ((A * x - 5 * A) * x + 8 * A) * x - 4 * A : 0.0;
  };
  const double src = (10 + 0.5) * 37.0 / 37.1 - 0.5;
  double want = 0;
  for (int k = static_cast<int>(std::floor(src)) - 1; k <= static_cast<int>(std::floor(src)) + 2; ++k)
    want += kernel(src - k) * k;
  CHECK(p[0][1 + 10 * 40 + 7][3].item<float>() == Approx(want).margin(1e-5));
  CHECK(std::abs(want - 10.0) > 0.03);  // not the stored row
}

TEST_CASE("Depth-Anything: input sizes, relative and metric heads", "[model][depth_anything]") {
  torch::NoGradGuard ng;
  DepthAnything rel(tiny(false));
  rel->eval();
  auto x = torch::randn({2, 3, 56, 84});
  auto y = rel->forward(x);
  CHECK(y.sizes() == c10::IntArrayRef({2, 56, 84}));
  CHECK((y >= 0).all().item<bool>());
  CHECK_THROWS_WITH(rel->forward(torch::randn({1, 3, 50, 84})), Catch::Contains("not a multiple of the patch size 14"));

  // The metric model: sigmoid · max_depth, so in (0, max_depth); the same
  // weights give max_depth · sigmoid(z) where the relative one gives relu(z).
  DepthAnything met(tiny(true));
  met->eval();
  load_state_dict(*met, state_dict(*rel));
  auto m = met->forward(x);
  CHECK((m > 0).all().item<bool>());
  CHECK((m < 20).all().item<bool>());
  const auto z = torch::logit(m / 20.0);
  CHECK(torch::allclose(torch::relu(z), y, 1e-3, 1e-3));
}

TEST_CASE("Depth-Anything in bf16 (the depth baseline's default on a bf16 CPU) stays near fp32", "[model][depth_anything][precision]") {
  // The DPT head's transposed convolutions included: LibTorch 1.13 computes a
  // CPU bf16 transposed convolution wrongly on AVX512 CPUs.
  ensure_cpu_bf16_kernels();  // as the depth baseline's choose_precision does
  torch::NoGradGuard ng;
  torch::manual_seed(5);
  DepthAnything ref(tiny(false));
  ref->eval();
  auto low = std::dynamic_pointer_cast<DepthAnythingImpl>(ref->clone());
  low->to(torch::kBFloat16);
  for (const int64_t side : {28, 56}) {
    INFO(side << " px");
    auto x = torch::randn({1, 3, side, side});
    auto a = ref->forward(x);
    auto b = low->forward(x.to(torch::kBFloat16)).to(torch::kFloat);
    REQUIRE(b.sizes() == a.sizes());
    // bf16's 8-bit mantissa through a few blocks: a few % of the map's spread.
    CHECK((a - b).abs().max().item<double>() < 0.05 * (a.max() - a.min()).item<double>() + 1e-3);
  }
}

TEST_CASE("Depth-Anything weights: a wrong state dict names its keys", "[model][depth_anything]") {
  const std::string dir = tmp_dir("depth_anything_keys");
  DepthAnything m(tiny());
  StateDict sd = state_dict(*m);
  sd.erase("depth_head.scratch.refinenet2.out_conv.bias");
  sd["pretrained.register_tokens"] = torch::zeros({1, 4, 32});
  save_state_dict_file(dir + "/bad.pth", sd);
  CHECK_THROWS_WITH(load_depth_anything_weights(*m, dir + "/bad.pth"),
                    Catch::StartsWith(dir + "/bad.pth") &&
                        Catch::Contains("missing: depth_head.scratch.refinenet2.out_conv.bias") &&
                        Catch::Contains("unexpected: pretrained.register_tokens"));
  // A deeper encoder's file into this one: the extra blocks are named.
  DepthAnythingOptions deeper = tiny();
  deeper.encoder().depth(5);
  DepthAnything d(deeper);
  save_state_dict_file(dir + "/deeper.pth", state_dict(*d));
  CHECK_THROWS_WITH(load_depth_anything_weights(*m, dir + "/deeper.pth"),
                    Catch::Contains("unexpected: pretrained.blocks.4."));
  CHECK_THROWS_AS(load_depth_anything_weights(*m, dir + "/none.pth"), omnidist::InputError);
}

TEST_CASE("Depth-Anything forward equals the PyTorch reference on official-format weights",
          "[model][depth_anything][python]") {
  if (!have_python_torch()) OD_SKIP_MISSING("/usr/bin/python3 with torch (Debian python3-torch)");
  const std::string root = tmp_dir("depth_anything_ref");
  const std::string cmd = std::string("/usr/bin/python3 ") + OMNIDIST_SOURCE_DIR +
                          "/tests/model/depth_anything_reference.py " + root +
                          " --max-depths 0,20 --sizes 518x518,280x420,518x252";
  REQUIRE(std::system(cmd.c_str()) == 0);
  for (int metric : {0, 20}) {
    const std::string dir = root + "/max_depth_" + std::to_string(metric);
    DepthAnything m(tiny(metric > 0));
    m->eval();
    // torch.save(state_dict) of an OrderedDict with _metadata, as released.
    load_depth_anything_weights(*m, dir + "/weights.pth");
    torch::NoGradGuard ng;
    for (const char* size : {"518x518", "280x420", "518x252"}) {
      INFO((metric > 0 ? "metric " : "relative ") << size);
      const auto x = load_tensor_file(dir + "/x_" + size + ".pt");
      const auto want = load_tensor_file(dir + "/y_" + size + ".pt");
      const auto got = m->forward(x);
      REQUIRE(got.sizes() == want.sizes());
      const double scale = want.abs().max().item<double>();
      CHECK(scale > 1e-3);  // a live output, not a dead ReLU
      CHECK((got - want).abs().max().item<double>() <= 1e-4 * scale);
    }
  }
}
