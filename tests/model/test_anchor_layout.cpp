// The per-anchor layout (model/anchor_layout.hpp): offsets for every
// combination of extras, counted here by hand, and the model's decode of the
// distance-scale channel against the formula.
#include "model_test_util.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/model/anchor_layout.hpp"
#include "omnidist/model/yolo.hpp"

using namespace omnidist::model;
using omnidist::test::cfg_path;

TEST_CASE("anchor layout: offsets of every combination of extras", "[model][layout]") {
  for (int64_t nc : {1, 2, 7}) {
    // box 0..3, obj 4, classes 5..4+nc, then the extras in order.
    const AnchorLayout none = AnchorLayout::of(nc, false);
    CHECK(none.no() == 5 + nc);
    CHECK(none.cls_end() == 5 + nc);
    CHECK(none.num_extras() == 0);
    CHECK_FALSE(none.has(Extra::kDistance));
    CHECK(none.det_column(Extra::kDistance) == -1);
    CHECK(none.det_columns() == 6);
    CHECK_THROWS_AS(none.channel(Extra::kDistance), omnidist::Error);

    const AnchorLayout d = AnchorLayout::of(nc, true);
    CHECK(d.no() == 6 + nc);
    CHECK(d.channel(Extra::kDistance) == 5 + nc);
    CHECK(d.det_column(Extra::kDistance) == 6);
    CHECK_FALSE(d.has(Extra::kDistanceScale));
    CHECK(d.det_columns() == 7);

    for (auto u : {DistanceUncertainty::kLaplace, DistanceUncertainty::kGaussian}) {
      const AnchorLayout ds = AnchorLayout::of(nc, true, u);
      CHECK(ds.no() == 7 + nc);
      CHECK(ds.channel(Extra::kDistance) == 5 + nc);
      CHECK(ds.channel(Extra::kDistanceScale) == 6 + nc);
      CHECK(ds.det_column(Extra::kDistance) == 6);
      CHECK(ds.det_column(Extra::kDistanceScale) == 7);
      CHECK(ds.det_columns() == 8);
      CHECK(ds.extra_names() == std::vector<std::string>{"distance", "distance_scale"});
      CHECK(AnchorLayout::from_columns(ds.no(), nc) == ds);
    }
    // A scale without a distance is no layout: of() drops it, the constructor refuses it.
    CHECK(AnchorLayout::of(nc, false, DistanceUncertainty::kLaplace) == none);
    CHECK_THROWS_AS(AnchorLayout(nc, {Extra::kDistanceScale}), omnidist::Error);
    CHECK_THROWS_AS(AnchorLayout(nc, {Extra::kDistanceScale, Extra::kDistance}), omnidist::Error);
    CHECK_THROWS_AS(AnchorLayout(nc, {Extra::kDistance, Extra::kDistance}), omnidist::Error);
    CHECK(AnchorLayout::from_columns(5 + nc, nc) == none);
    CHECK(AnchorLayout::from_columns(6 + nc, nc) == d);
    CHECK_THROWS_AS(AnchorLayout::from_columns(8 + nc, nc), omnidist::Error);
    CHECK_THROWS_AS(AnchorLayout::from_columns(4 + nc, nc), omnidist::Error);
  }
  CHECK(AnchorLayout::of(2, true, DistanceUncertainty::kLaplace).describe() ==
        "cx,cy,w,h (px), obj, cls_0..cls_1, distance (m), distance_scale (b, normalised units)");
  CHECK(parse_distance_uncertainty("gaussian") == DistanceUncertainty::kGaussian);
  CHECK_THROWS_WITH(parse_distance_uncertainty("cauchy"), Catch::Contains("'cauchy'"));
}

TEST_CASE("anchor layout: the model's head and decode follow it", "[model][layout]") {
  torch::manual_seed(0);
  for (const char* u : {"none", "laplace", "gaussian"}) {
    DYNAMIC_SECTION(u) {
      Yolo m(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(2).distance_head(DistanceHeadOptions().uncertainty(parse_distance_uncertainty(u))));
      const AnchorLayout& l = m->layout();
      CHECK(l == anchor_layout(m->options()));
      CHECK(m->no() == l.no());
      CHECK(m->detect()->no() == l.no());
      m->eval();
      torch::NoGradGuard ng;
      auto out = m->forward(torch::rand({1, 3, 64, 64}));
      REQUIRE(out.decoded.size(2) == l.no());
      REQUIRE(out.levels[0].size(-1) == l.no());
      if (!l.has(Extra::kDistanceScale)) continue;
      // decoded b = exp(min + (max − min)·σ(raw)), in (1e-4, 1].
      auto raw = out.levels[0].select(-1, l.channel(Extra::kDistanceScale)).reshape(-1);
      auto got = out.decoded.narrow(1, 0, raw.numel()).select(-1, l.channel(Extra::kDistanceScale)).reshape(-1);
      for (int64_t i = 0; i < raw.numel(); i += 97)
        CHECK(got[i].item<double>() ==
              Approx(distance_scale_from_sigmoid(1.0 / (1.0 + std::exp(-raw[i].item<double>())))).epsilon(1e-5));
      CHECK(got.min().item<double>() >= 1e-4 * (1 - 1e-5));
      CHECK(got.max().item<double>() <= 1.0);
    }
  }
  CHECK_THROWS_WITH(Yolo(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(1).distance(false).distance_head(
                             DistanceHeadOptions().uncertainty(DistanceUncertainty::kLaplace))),
                    Catch::Contains("needs the distance output"));
}

TEST_CASE("anchor layout: the scale rows learn on the features, not into them", "[model][layout]") {
  torch::manual_seed(0);
  Yolo m(YoloOptions(cfg_path("yolov7-tiny.yaml")).nc(1).distance_head(DistanceHeadOptions().uncertainty(DistanceUncertainty::kLaplace)));
  m->train();
  // Fresh scale rows: zero weights, b = kDistanceScaleInit everywhere.
  {
    m->eval();
    torch::NoGradGuard ng;
    auto out = m->forward(torch::rand({1, 3, 64, 64}));
    auto b = out.decoded.select(-1, m->layout().channel(Extra::kDistanceScale));
    // (IDetect's ImplicitM, ~N(1, 0.02), scales every row a little.)
    CHECK(b.min().item<double>() == Approx(kDistanceScaleInit).epsilon(0.1));
    CHECK(b.max().item<double>() == Approx(kDistanceScaleInit).epsilon(0.1));
    m->train();
  }
  for (auto& p : m->parameters()) p.mutable_grad() = torch::Tensor();
  torch::nn::init::normal_(m->detect()->m[0]->as<torch::nn::Conv2dImpl>()->weight, 0, 0.01);  // non-zero rows
  const auto x = torch::rand({1, 3, 64, 64});
  auto out = m->forward(x);
  const int64_t s = m->layout().channel(Extra::kDistanceScale), d = m->layout().channel(Extra::kDistance);
  out.levels[0].select(-1, s).sum().backward();
  int64_t backbone_with_grad = 0;
  for (const auto& p : m->named_parameters())
    if (p.key().rfind("model.0.", 0) == 0 && p.value().grad().defined()) backbone_with_grad += p.value().grad().abs().sum().item<double>() > 0;
  CHECK(backbone_with_grad == 0);
  auto w = m->detect()->m[0]->as<torch::nn::Conv2dImpl>()->weight;
  REQUIRE(w.grad().defined());
  CHECK(w.grad()[s].abs().sum().item<double>() > 0);   // the scale row of anchor 0 learns
  CHECK(w.grad()[d].abs().sum().item<double>() == 0);  // the distance row gets nothing from it
  // The distance row's loss does reach the backbone.
  for (auto& p : m->parameters()) p.mutable_grad() = torch::Tensor();
  m->forward(x).levels[0].select(-1, d).sum().backward();
  backbone_with_grad = 0;
  for (const auto& p : m->named_parameters())
    if (p.key().rfind("model.0.", 0) == 0 && p.value().grad().defined()) backbone_with_grad += p.value().grad().abs().sum().item<double>() > 0;
  CHECK(backbone_with_grad > 0);
}
