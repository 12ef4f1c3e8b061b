// Model builder: parameter counts against the official figures, state_dict
// names, output shapes, YAML errors.
#include "model_test_util.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/model/yolo.hpp"
#include "omnidist/model/yolo_config.hpp"

using namespace omnidist::model;
using omnidist::test::cfg_path;

static int64_t params(const std::string& cfg, int nc, bool dist = false) {
  Yolo m(YoloOptions(cfg_path(cfg)).nc(nc).distance(dist));
  return m->num_parameters();
}

TEST_CASE("parameter counts match the official code", "[model][params]") {
  // Official "Model Summary" figures: deploy yolov7 (Detect) nc=80: 37,620,125;
  // yolov7 IDetect nc=1: 37,196,556 (issues #504, #256); nc=16: Detect
  // 37,275,485 / IDetect 37,277,466 (issue #1085).
  CHECK(params("deploy/yolov7.yaml", 80) == 37620125);
  CHECK(params("deploy/yolov7.yaml", 16) == 37275485);
  CHECK(params("yolov7.yaml", 16) == 37277466);
  CHECK(params("yolov7.yaml", 1) == 37196556);
  // IDetect adds Σch (ImplicitA) + na·no per level (ImplicitM) to Detect.
  CHECK(params("yolov7.yaml", 80) == 37620125 + 1792 + 3 * 3 * 85);
  CHECK(params("deploy/yolov7.yaml", 1) == 37620125 - (1792 + 3) * 3 * 79);
  // Tiny: checked through the official fused summary below (6,219,709).
  CHECK(params("yolov7-tiny.yaml", 80) == 6228762);
  CHECK(params("deploy/yolov7-tiny.yaml", 80) == 6228762 - 896 - 765);
  CHECK(params("yolov7-tiny.yaml", 1) == 6228762 - (896 + 3 + 3) * 3 * 79);
  CHECK(params("deploy/yolov7-tiny.yaml", 1) == 6228762 - 896 - 765 - (896 + 3) * 3 * 79);
  // Issue #958 reports 6,022,129 for a tiny model with a Detect head: nc = 4.
  CHECK(params("deploy/yolov7-tiny.yaml", 4) == 6022129);
}

TEST_CASE("tiny fused count reproduces the official fused summary", "[model][params]") {
  Yolo m(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(80).distance(false));
  m->eval();
  m->fuse();
  // Official "Fusing layers... Model Summary: 200 layers, 6219709 parameters"
  // (BN folded into conv biases, implicit terms folded into m).
  CHECK(m->num_parameters() == 6219709);
  Yolo d(YoloOptions(cfg_path("deploy/yolov7-tiny.yaml")).nc(80).distance(false));
  d->fuse();
  CHECK(d->num_parameters() == 6219709);
}

TEST_CASE("extras add rows to the head only", "[model][params]") {
  const auto base = params("yolov7-tiny.yaml", 1, false);
  const auto dist = params("yolov7-tiny.yaml", 1, true);
  // One row per anchor in each m conv (weights + bias) and in each ImplicitM.
  CHECK(dist - base == (896 + 3) * 3 + 3 * 3);
}

TEST_CASE("state_dict names mirror the official keys", "[model][names]") {
  Yolo full(YoloOptions(cfg_path("yolov7.yaml")).nc(80).camera_height(true));
  auto p = full->named_parameters();
  auto b = full->named_buffers();
  for (auto k : {"model.0.conv.weight", "model.0.bn.weight", "model.51.cv1.conv.weight", "model.51.cv7.bn.bias",
                 "model.102.rbr_dense.0.weight", "model.102.rbr_dense.1.weight", "model.102.rbr_1x1.0.weight",
                 "model.105.m.0.weight", "model.105.m.2.bias", "model.105.ia.0.implicit", "model.105.im.2.implicit",
                 "height_head.0.weight", "height_head.2.bias"})
    CHECK(p.contains(k));
  for (auto k : {"model.0.bn.running_mean", "model.0.bn.running_var", "model.0.bn.num_batches_tracked",
                 "model.105.anchors", "model.105.anchor_grid"})
    CHECK(b.contains(k));
  CHECK_FALSE(p.contains("model.0.conv.bias"));
  CHECK(b["model.105.anchors"].sizes() == torch::IntArrayRef({3, 3, 2}));
  CHECK(b["model.105.anchor_grid"].sizes() == torch::IntArrayRef({3, 1, 3, 1, 1, 2}));
  CHECK(b["model.105.anchors"][2][2][1].item<float>() == Approx(401.0 / 32));
  CHECK(full->strides() == std::vector<int64_t>({8, 16, 32}));
  CHECK(full->anchors()[0][1][0].item<float>() == Approx(19));
}

TEST_CASE("forward shapes, decode, distance and height heads", "[model][forward]") {
  Yolo m(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(2).camera_height(true).distance_head(DistanceHeadOptions().d_max(50)));
  m->train();
  auto out = m->forward(torch::randn({2, 3, 64, 96}));
  REQUIRE(out.levels.size() == 3);
  CHECK(out.levels[0].sizes() == torch::IntArrayRef({2, 3, 8, 12, 8}));
  CHECK(out.levels[2].sizes() == torch::IntArrayRef({2, 3, 2, 3, 8}));
  CHECK_FALSE(out.decoded.defined());
  CHECK(out.height_logit.sizes() == torch::IntArrayRef({2}));
  CHECK_FALSE(out.height_m.defined());

  m->eval();
  torch::NoGradGuard ng;
  out = m->forward(torch::randn({1, 3, 64, 64}));
  const int64_t A = 3 * (8 * 8 + 4 * 4 + 2 * 2);
  REQUIRE(out.decoded.sizes() == torch::IntArrayRef({1, A, 8}));
  auto d = out.decoded.select(2, 7);
  CHECK(d.min().item<float>() >= 0.0f);
  CHECK(d.max().item<float>() <= 50.0f);
  // Distance decode = σ(raw)·d_max on the first cell / anchor.
  auto raw = out.levels[0][0][0][0][0][7];
  CHECK(out.decoded[0][0][7].item<float>() == Approx(torch::sigmoid(raw).item<float>() * 50).epsilon(1e-5));
  // xy = (2σ − 0.5 + grid)·stride at cell (0, 1) of level 0.
  auto r = out.levels[0][0][0][0][1];
  CHECK(out.decoded[0][1][0].item<float>() ==
        Approx(((torch::sigmoid(r[0]) * 2 - 0.5 + 1) * 8).item<float>()).epsilon(1e-5));
  CHECK(out.decoded[0][1][2].item<float>() ==
        Approx((torch::sigmoid(r[2]) * 2).pow(2).item<float>() * 10).epsilon(1e-5));
  CHECK(out.height_m.min().item<float>() >= 0.0f);
  CHECK(out.height_m.max().item<float>() <= 10.0f);
  CHECK_THROWS_WITH(m->forward(torch::rand({1, 3, 64, 40})), Catch::Contains("multiples of 32"));
  CHECK_THROWS_WITH(m->forward(torch::rand({1, 64, 64})), Catch::Contains("B×3×H×W"));
}

TEST_CASE("model options from a config: the head keys parsed, a bad value named by its key", "[model][config]") {
  using omnidist::Config;
  const auto o = yolo_options_from_config(
      Config::defaults({"model.dist_norm=log", "model.distance_uncertainty=gaussian",
                        "model.distance_head=geometric_prior", "model.prior_height=predicted",
                        "model.camera_height=true", "model.h_max=7", "model.prior_log_range=0.5"}),
      2, 30.0);
  CHECK(o.nc() == 2);
  CHECK(o.camera_height());
  const auto& d = o.distance_head();
  CHECK(d.d_max() == 30.0);
  CHECK(d.norm() == DistanceNorm::kLog);
  CHECK(d.kind() == DistanceHeadKind::kGeometricPrior);
  CHECK(d.prior_height() == PriorHeight::kPredicted);
  CHECK(d.prior_log_range() == 0.5);
  CHECK(d.uncertainty() == DistanceUncertainty::kGaussian);
  CHECK(o.height_head().h_max() == 7.0);
  // The defaults are the paper's head: learned, linear, no scale.
  const auto def = yolo_options_from_config(Config::defaults(), 1, 12.0).distance_head();
  CHECK(def.kind() == DistanceHeadKind::kLearned);
  CHECK(def.norm() == DistanceNorm::kLinear);
  CHECK(def.uncertainty() == DistanceUncertainty::kNone);
  for (const char* key : {"model.dist_norm", "model.distance_head", "model.prior_height", "model.distance_uncertainty"})
    DYNAMIC_SECTION(key) {
      CHECK_THROWS_WITH(yolo_options_from_config(Config::defaults({std::string(key) + "=cubic"}), 1, 10.0),
                        Catch::Contains(key) && Catch::Contains("'cubic'"));
    }
  // Every value the parsers take prints back as itself.
  for (const char* s : {"linear", "log"}) CHECK(to_string(parse_distance_norm(s)) == s);
  for (const char* s : {"learned", "geometric_prior"}) CHECK(to_string(parse_distance_head_kind(s)) == s);
  for (const char* s : {"nominal", "predicted"}) CHECK(to_string(parse_prior_height(s)) == s);
}

TEST_CASE("distance normalisation round trips", "[model][distance]") {
  for (DistanceNorm norm : {DistanceNorm::kLinear, DistanceNorm::kLog}) {
    const auto o = DistanceHeadOptions().d_max(80).norm(norm);
    for (double d : {0.0, 1.5, 40.0, 80.0}) CHECK(denormalize_distance(normalize_distance(d, o), o) == Approx(d).margin(1e-9));
    CHECK(normalize_distance(80.0, o) == Approx(1.0));
    CHECK(normalize_distance(0.0, o) == Approx(0.0));
    auto t = torch::tensor({0.0, 3.0, 80.0}, torch::kDouble);
    CHECK(torch::allclose(denormalize_distance(normalize_distance(t, o), o), t));
  }
}

TEST_CASE("bias init follows the official rule", "[model][init]") {
  Yolo m(YoloOptions(cfg_path("deploy/yolov7-tiny.yaml")).nc(3).distance(true));
  auto b = m->named_parameters()["model.77.m.0.bias"].view({3, 9});
  // Default conv bias is U(-1/sqrt(fan_in), ..) with fan_in = 128: |b0| < 0.09.
  CHECK(b[0][4].item<float>() == Approx(std::log(8.0 / std::pow(640.0 / 8, 2))).margin(0.09));
  CHECK(b[1][5].item<float>() == Approx(std::log(0.6 / (3 - 0.99))).margin(0.09));
  CHECK(std::abs(b[2][8].item<float>()) < 0.09);  // distance row left at default init
}

TEST_CASE("model YAML errors name file and line", "[model][yaml]") {
  auto expect = [](const std::string& text, const std::string& needle) {
    try {
      parse_model_spec(text, "bad.yaml");
      FAIL("no error for: " << needle);
    } catch (const omnidist::InputError& e) {
      INFO(e.what());
      CHECK(std::string(e.what()).find(needle) != std::string::npos);
      CHECK(std::string(e.what()).find("bad.yaml") != std::string::npos);
    }
  };
  expect("nc: 1\nanchors: [[1,2,3]]\nbackbone: []\nhead: []\n", "even number");
  expect("nc: 1\nbogus: 2\n", "unknown key 'bogus'");
  expect("nc: 1\nanchors: [[1,2]]\nbackbone:\n  [[-1, 1, Conv]]\nhead: []\n", "bad.yaml:4");
  expect("nc: 1\nanchors: [[1,2]]\nbackbone:\n  [[3, 1, Conv, [8]]]\nhead: []\n", "earlier layer");
  expect("nc: [1\n", "YAML syntax");
  // Builder errors (unknown module) also carry the line.
  auto spec_text = "nc: 1\nanchors: [[1,2]]\nbackbone:\n  [[-1, 1, Conv, [8, 3, 1]],\n   [-1, 1, Foo, []]]\nhead: []\n";
  const std::string path = std::string(OMNIDIST_BINARY_DIR) + "/bad_model.yaml";
  { std::ofstream(path) << spec_text; }
  try {
    Yolo m{YoloOptions(path)};
    FAIL("no error");
  } catch (const omnidist::InputError& e) {
    CHECK(std::string(e.what()).find("bad_model.yaml:5") != std::string::npos);
    CHECK(std::string(e.what()).find("'Foo'") != std::string::npos);
  }
}

TEST_CASE("depth and width multiples", "[model][yaml]") {
  const std::string path = std::string(OMNIDIST_BINARY_DIR) + "/scaled_model.yaml";
  {
    std::ofstream f(path);
    f << "nc: 2\ndepth_multiple: 0.67\nwidth_multiple: 0.5\n"
         "anchors:\n  - [10,13, 16,30]\n  - [30,61, 62,45]\n"
         "backbone:\n"
         "  [[-1, 1, Conv, [32, 3, 2]],\n"   // 0: 16 channels, /2
         "   [-1, 3, Conv, [32, 3, 1]],\n"   // 1: round(3·0.67) = 2 repeats
         "   [-1, 1, Conv, [64, 3, 2]],\n"   // 2: 32 channels, /4
         "   [-1, 1, MP, []]]\n"             // 3: /8
         "head:\n"
         "  [[-1, 1, nn.Upsample, [None, 2, 'nearest']],\n"  // 4: /4
         "   [[-1, 2], 1, Concat, [1]],\n"                   // 5: 64 channels
         "   [[5, 3], 1, Detect, [nc, anchors]]]\n";
  }
  Yolo m{YoloOptions(path).nc(2).distance(false)};
  auto p = m->named_parameters();
  CHECK(p["model.0.conv.weight"].size(0) == 16);
  CHECK(p.contains("model.1.0.conv.weight"));
  CHECK(p.contains("model.1.1.conv.weight"));
  CHECK_FALSE(p.contains("model.1.2.conv.weight"));
  CHECK(m->layers()[1].number == 2);
  CHECK(p["model.6.m.0.weight"].sizes() == torch::IntArrayRef({14, 64, 1, 1}));
  CHECK(m->strides() == std::vector<int64_t>({4, 8}));
  m->eval();
  torch::NoGradGuard ng;
  auto out = m->forward(torch::rand({1, 3, 32, 32}));
  CHECK(out.levels[0].sizes() == torch::IntArrayRef({1, 2, 8, 8, 7}));
  CHECK(out.decoded.sizes() == torch::IntArrayRef({1, 2 * (64 + 16), 7}));
  torch::manual_seed(9);
  auto x = torch::rand({1, 3, 32, 32});
  auto before = m->forward(x).decoded;
  m->fuse();  // repeats inside a Sequential are fused too
  CHECK_FALSE(m->named_parameters().contains("model.1.0.bn.weight"));
  CHECK(torch::allclose(m->forward(x).decoded, before, 1e-4, 1e-4));
}
