// The geometric-prior distance head (model/geo_prior.hpp, engine/geo_prior_setup.hpp)
// against the geometry layer: the torch prior equals foot_point_distance on
// random boxes and calibrations for every lens model; at initialisation the
// hybrid's distances equal Y7-Geo's; the distance term moves the correction,
// never the boxes.
#include "catch_torch.hpp"

#include <cmath>
#include <random>

#include "omnidist/engine/geo_prior_setup.hpp"
#include "omnidist/engine/low_precision_copy.hpp"
#include "omnidist/eval/distance_estimator.hpp"
#include "omnidist/geometry/foot_point.hpp"
#include "omnidist/model/device_precision.hpp"
#include "omnidist/model/yolo.hpp"

using namespace omnidist;
using geometry::Lens;

namespace {
constexpr double kPi = 3.14159265358979323846;

// A random rig of lens model `m` whose image circle about fills a W x H image.
geometry::Calibration random_calibration(int m, std::mt19937& rng) {
  std::uniform_real_distribution<double> U(0, 1);
  geometry::Calibration c;
  c.width = 160 + int(U(rng) * 160);
  c.height = 120 + int(U(rng) * 160);
  c.cx = 0.5 * c.width + (U(rng) - 0.5) * 12;
  c.cy = 0.5 * c.height + (U(rng) - 0.5) * 12;
  c.camera_height = 1.5 + 6 * U(rng);
  const double R = 0.5 * std::min(c.width, c.height);
  const double half = (90 + 10 * U(rng)) * kPi / 180;
  switch (m) {
    case 0: c.lens = Lens::equidistant(R / half); break;
    case 1: c.lens = Lens::equisolid(R / (2 * std::sin(0.5 * half))); break;
    case 2: c.lens = Lens::stereographic(R / (2 * std::tan(0.5 * half))); break;
    case 3: c.lens = Lens::orthographic(R * 1.02); break;
    case 4: c.lens = Lens::kannala_brandt(R / half, {-0.01, 0.0008, 0, 0}); break;
    default: {
      std::vector<double> th, r;
      for (int d = 5; d <= 100; d += 5) {
        double t = d * kPi / 180;
        th.push_back(t);
        r.push_back(1.6 * (t - 0.04 * t * t * t + 0.004 * std::pow(t, 5)));
      }
      c.lens = Lens::table(th, r, 1.6 * (half - 0.04 * std::pow(half, 3) + 0.004 * std::pow(half, 5)) / R);
    }
  }
  if (U(rng) < 0.7) c.pose = geometry::Pose{1.0, (U(rng) - 0.5) * 0.1, (U(rng) - 0.5) * 0.1, U(rng)};
  return c;
}

// A random rig of lens model `m` on a side × side network input with the
// principal point at (cx, cy); `level`: no pose (a level camera).
geometry::Calibration square_calibration(int m, unsigned seed, int side, double cx, double cy, bool level) {
  std::mt19937 rng(seed);
  auto c = random_calibration(m, rng);
  c.width = c.height = side;
  c.cx = cx, c.cy = cy;
  if (level) c.pose.reset();
  return c;
}

model::YoloOptions tiny_options(bool height_head = false) {
  using model::PriorHeight;
  return model::YoloOptions("yolov7-tiny").nc(1).camera_height(height_head).distance_head(
      model::DistanceHeadOptions().d_max(40.0).kind(model::DistanceHeadKind::kGeometricPrior)
          .prior_height(height_head ? PriorHeight::kPredicted : PriorHeight::kNominal));
}

}  // namespace

TEST_CASE("torch prior equals foot_point_distance for every lens model", "[geo_prior]") {
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> U(0, 1);
  for (int m = 0; m < 6; ++m) {
    for (int trial = 0; trial < 3; ++trial) {
      const auto calib = random_calibration(m, rng);
      model::GeoPrior prior;
      prior->set(engine::geo_prior_table(calib));
      const geometry::Camera cam = calib.camera();
      // Network input: the calibration image letterboxed into a square.
      const int64_t S = 256;
      const double s = std::min(double(S) / calib.width, double(S) / calib.height);
      const double px = 0.5 * (S - calib.width * s), py = 0.5 * (S - calib.height * s);
      const int n = 400;
      auto boxes = torch::empty({n, 4}, torch::kFloat);
      std::vector<geometry::PixelBox> pb;
      for (int i = 0; i < n; ++i) {
        double x1 = U(rng) * calib.width, y1 = U(rng) * calib.height;
        double x2 = std::min<double>(calib.width, x1 + 2 + U(rng) * 40), y2 = std::min<double>(calib.height, y1 + 2 + U(rng) * 40);
        pb.push_back({x1, y1, x2, y2});
        boxes[i][0] = float(0.5 * (x1 + x2) * s + px);
        boxes[i][1] = float(0.5 * (y1 + y2) * s + py);
        boxes[i][2] = float((x2 - x1) * s);
        boxes[i][3] = float((y2 - y1) * s);
      }
      auto [g, valid] = prior->unit_distance(boxes, S, S);
      int compared = 0, holds_pp = 0;
      for (int i = 0; i < n; ++i) {
        const auto& b = pb[size_t(i)];
        const bool pp_inside = calib.cx >= b.x1 && calib.cx <= b.x2 && calib.cy >= b.y1 && calib.cy <= b.y2;
        auto d = geometry::foot_point_distance(b, cam);
        INFO("lens " << to_string(calib.lens.model()) << " box " << b.x1 << "," << b.y1 << "," << b.x2 << "," << b.y2);
        if (pp_inside) {  // no prior: the head falls back to its learned output
          CHECK_FALSE(valid[i].item<bool>());
          ++holds_pp;
          continue;
        }
        if (!d || *d > 200) {  // misses the ground (or grazes the horizon)
          if (!d) CHECK_FALSE(valid[i].item<bool>());
          continue;
        }
        REQUIRE(valid[i].item<bool>());
        const double dt = g[i].item<double>() * calib.camera_height;
        CHECK(dt == Approx(*d).epsilon(5e-4).margin(1e-4));
        ++compared;
      }
      CHECK(compared > n / 3);  // the rest: holds the principal point, misses the ground, or grazes it
    }
  }
}

TEST_CASE("the hybrid head equals Y7-Geo at initialisation and falls back off the prior", "[geo_prior]") {
  torch::manual_seed(0);
  std::mt19937 rng(5);
  auto calib = random_calibration(5, rng);
  calib.width = calib.height = 96;  // the network input is the calibration image
  calib.cx = 50.5, calib.cy = 46.0;
  calib.lens = calib.lens.scaled(1.0);
  model::Yolo net(tiny_options());
  net->set_geo_prior(engine::geo_prior_table(calib));
  net->eval();
  torch::NoGradGuard ng;
  auto out = net->forward(torch::rand({2, 3, 96, 96}));
  const auto dec = out.decoded;  // [2, A, 7]
  eval::GeometricDistance geo(calib, 40.0);
  const int64_t A = dec.size(1);
  int on_prior = 0, off_prior = 0;
  for (int64_t b = 0; b < 2; ++b)
    for (int64_t a = 0; a < A; a += 7) {
      auto r = dec[b][a];
      const float cx = r[0].item<float>(), cy = r[1].item<float>(), w = r[2].item<float>(), h = r[3].item<float>();
      eval::Detection d{cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2, 1.0f, 0};
      const bool pp_inside = d.x1 <= calib.cx && calib.cx <= d.x2 && d.y1 <= calib.cy && calib.cy <= d.y2;
      const geometry::PixelBox pb{d.x1, d.y1, d.x2, d.y2};
      auto fp = geometry::foot_point_distance(pb, calib.camera());
      const auto foot = geometry::foot_point(pb, calib.camera());
      const bool in_image = foot.x() >= 0 && foot.x() <= 96 && foot.y() >= 0 && foot.y() <= 96;
      const double got = r[6].item<double>();
      if (pp_inside) {  // off the prior the learned output stays: sigmoid(0)·d_max at init
        CHECK(got == Approx(20.0).epsilon(1e-5));
        ++off_prior;
        continue;
      }
      if (!fp || !in_image) continue;
      CHECK(got == Approx(geo.estimate_box(d, {96, 96})).epsilon(1e-3).margin(1e-3));
      ++on_prior;
    }
  CHECK(on_prior > 100);
  CHECK(off_prior > 0);
}

TEST_CASE("the distance term reaches the correction and not the box", "[geo_prior]") {
  torch::manual_seed(1);
  const auto calib = square_calibration(1, 9, 64, 32.5, 32.5, /*level=*/true);

  SECTION("raw levels") {
    model::GeoPrior prior;
    prior->set(engine::geo_prior_table(calib));
    auto raw = (torch::randn({1, 2, 4, 4, 7}) * 0.5).requires_grad_(true);
    // Decode as Detect does, at stride 16 with 20 px anchors.
    auto y = raw.detach().sigmoid();
    auto yv = torch::arange(4).view({4, 1}).expand({4, 4}), xv = torch::arange(4).view({1, 4}).expand({4, 4});
    auto grid = torch::stack({xv, yv}, 2).view({1, 1, 4, 4, 2}).to(torch::kFloat);
    auto xy = (y.narrow(-1, 0, 2) * 2 - 0.5 + grid) * 16, wh = (y.narrow(-1, 2, 2) * 2).pow(2) * 20;
    auto dec = torch::cat({xy, wh, y.narrow(-1, 4, 3)}, -1).view({1, -1, 7});
    model::GeoPriorHeadOptions o;
    o.channel = 6;
    o.d_max = 40;
    auto lv = model::apply_geo_prior({raw}, dec, *prior, o, 64, 64);
    auto loss = (lv[0].select(-1, 6).sigmoid() - 0.3).abs().sum();
    loss.backward();
    auto gbox = raw.grad().narrow(-1, 0, 4);
    CHECK(gbox.abs().max().item<double>() == 0.0);
    CHECK(raw.grad().select(-1, 6).abs().max().item<double>() > 0.0);
    // Finite difference of the loss in one distance logit.
    auto [g, valid] = prior->unit_distance(dec.narrow(-1, 0, 4), 64, 64);
    int64_t k = -1;
    for (int64_t i = 0; i < valid.size(1); ++i)
      if (valid[0][i].item<bool>()) { k = i; break; }
    REQUIRE(k >= 0);
    const double e = 1e-2;
    auto f = [&](double delta) {
      auto r2 = raw.detach().clone();
      r2.view({-1, 7})[k][6] += delta;
      auto l2 = model::apply_geo_prior({r2}, dec, *prior, o, 64, 64);
      return (l2[0].select(-1, 6).sigmoid() - 0.3).abs().sum().item<double>();
    };
    const double fd = (f(e) - f(-e)) / (2 * e);
    CHECK(raw.grad().view({-1, 7})[k][6].item<double>() == Approx(fd).epsilon(1e-2).margin(1e-4));
  }

  SECTION("the model: distance rows learn, box rows and (nominal) nothing else of the head") {
    for (bool predicted : {false, true}) {
      model::Yolo net(tiny_options(predicted));
      net->set_geo_prior(engine::geo_prior_table(calib));
      net->train();
      auto out = net->forward(torch::rand({2, 3, 64, 64}));
      torch::Tensor loss = torch::zeros({});
      for (auto& l : out.levels) loss = loss + (l.select(-1, 6).sigmoid() - 0.2).abs().mean();
      loss.backward();
      auto det = net->detect();
      const int64_t no = det->no();
      double box_grad = 0, dist_grad = 0;
      for (int64_t i = 0; i < det->nl(); ++i) {
        auto w = det->m[i]->as<torch::nn::Conv2dImpl>()->weight.grad().view({det->na(), no, -1});
        box_grad += w.narrow(1, 0, 4).abs().sum().item<double>();
        dist_grad += w.select(1, 6).abs().sum().item<double>();
      }
      CHECK(box_grad == 0.0);
      CHECK(dist_grad > 0.0);
      if (predicted) {
        // With the predicted height the distance term constrains the height head.
        double hg = 0;
        for (auto& p : net->height_head->parameters()) hg += p.grad().abs().sum().item<double>();
        CHECK(hg > 0.0);
      }
    }
  }
}

TEST_CASE("polar inputs: features by hand, zero at init, trained by the distance term alone", "[geo_prior]") {
  torch::manual_seed(3);
  const auto calib = square_calibration(0, 11, 64, 30.0, 34.0, /*level=*/true);
  model::GeoPrior prior;
  const auto table = engine::geo_prior_table(calib);
  prior->set(table);
  // Foot points by hand: a box right of the principal point (foot on its
  // left edge, at the pp's height), one below it (foot on its top edge), one
  // holding it (foot = pp: ρ 0, φ conventionally 0).
  auto boxes = torch::tensor({{50.f, 34.f, 8.f, 4.f}, {30.f, 50.f, 6.f, 10.f}, {31.f, 33.f, 6.f, 6.f}});
  auto f = prior->polar_features(boxes, 64, 64);
  const double r_end = table.r_step * double(model::kGeoPriorLutSize - 1);
  REQUIRE(f.size(-1) == model::kGeoPriorPolarFeatures);
  CHECK(f[0][0].item<double>() == Approx(16.0 / r_end).epsilon(1e-5));
  CHECK(f[0][1].item<double>() == Approx(16.0 * 16.0 / (r_end * r_end)).epsilon(1e-5));
  CHECK(f[0][2].item<double>() == Approx(1.0));
  CHECK(f[0][3].item<double>() == Approx(0.0).margin(1e-6));
  CHECK(f[1][0].item<double>() == Approx(11.0 / r_end).epsilon(1e-5));
  CHECK(f[1][2].item<double>() == Approx(0.0).margin(1e-6));
  CHECK(f[1][3].item<double>() == Approx(1.0));
  CHECK(f[2][0].item<double>() == 0.0);
  CHECK(f[2][2].item<double>() == 1.0);

  // Same seed, same weights: the polar head is built after everything else.
  torch::manual_seed(3);
  auto polar = tiny_options();
  polar.distance_head().prior_polar(true);
  model::Yolo net(polar);
  torch::manual_seed(3);
  model::Yolo plain(tiny_options());
  net->set_geo_prior(table);
  plain->set_geo_prior(table);
  plain->train();
  REQUIRE(!net->prior_polar_head.is_empty());
  net->train();
  auto x = torch::rand({2, 3, 64, 64});
  auto out = net->forward(x);
  {  // at init the polar term is 0: the distances equal the model without it
    torch::NoGradGuard ng;
    auto ref = plain->forward(x);
    for (size_t l = 0; l < out.levels.size(); ++l)
      CHECK(torch::allclose(out.levels[l].select(-1, 6), ref.levels[l].select(-1, 6), 1e-5, 1e-6));
  }
  torch::Tensor loss = torch::zeros({});
  for (auto& l : out.levels) loss = loss + (l.select(-1, 6).sigmoid() - 0.2).abs().mean();
  loss.backward();
  double g = 0;
  for (auto& p : net->prior_polar_head->parameters()) g += p.grad().abs().sum().item<double>();
  CHECK(g > 0.0);
  auto det = net->detect();
  double box_grad = 0;
  for (int64_t i = 0; i < det->nl(); ++i)
    box_grad += det->m[i]->as<torch::nn::Conv2dImpl>()->weight.grad().view({det->na(), det->no(), -1})
                    .narrow(1, 0, 4).abs().sum().item<double>();
  CHECK(box_grad == 0.0);
  CHECK_THROWS_WITH(model::Yolo(model::YoloOptions("yolov7-tiny").nc(1).distance_head(
                        model::DistanceHeadOptions().prior_polar(true))),
                    Catch::Contains("prior_polar"));
}

TEST_CASE("distance_head options are checked", "[geo_prior]") {
  CHECK_THROWS_WITH(model::parse_distance_head_kind("prior"), Catch::Contains("'prior'"));
  CHECK_THROWS_WITH(model::Yolo(model::YoloOptions("yolov7-tiny").nc(1).distance_head(
                        model::DistanceHeadOptions()
                            .kind(model::DistanceHeadKind::kGeometricPrior)
                            .prior_height(model::PriorHeight::kPredicted))),
                    Catch::Contains("camera-height head"));
  model::Yolo learned(model::YoloOptions("yolov7-tiny").nc(1));
  CHECK(learned->geo_prior.is_empty());
  model::Yolo net(tiny_options());
  CHECK_FALSE(net->geo_prior->ready());
  CHECK_THROWS_WITH(net->forward(torch::rand({1, 3, 64, 64})), Catch::Contains("no calibration"));
}

TEST_CASE("a bf16 hybrid keeps its head and prior in fp32: distances are Y7-Geo's on its own boxes", "[geo_prior][precision]") {
  torch::manual_seed(0);
  const auto calib = square_calibration(5, 5, 96, 50.5, 46.0, /*level=*/false);
  const auto dtype = GENERATE(torch::kFloat, torch::kBFloat16);
  model::Yolo net(tiny_options(/*height_head=*/true));
  net->set_geo_prior(engine::geo_prior_table(calib));
  net->eval();
  model::set_compute_dtype(*net, dtype);
  CHECK(model::compute_dtype(*net) == dtype);
  for (auto& p : net->detect()->parameters()) CHECK(p.scalar_type() == torch::kFloat);
  for (auto& p : net->height_head->parameters()) CHECK(p.scalar_type() == torch::kFloat);
  for (auto& b : net->geo_prior->buffers()) CHECK(b.scalar_type() == torch::kFloat);
  torch::NoGradGuard ng;
  auto out = net->forward(torch::rand({1, 3, 96, 96}));
  REQUIRE(out.decoded.scalar_type() == torch::kFloat);
  REQUIRE(out.height_logit.scalar_type() == torch::kFloat);
  // Predicted height: the geometric estimate of every box must use it, so
  // compare with Y7-Geo through a calibration at the predicted height.
  auto c = calib;
  REQUIRE(out.height_m.defined());
  c.camera_height = out.height_m[0].item<double>();
  eval::GeometricDistance geo(c, 40.0);
  int on_prior = 0;
  const auto dec = out.decoded[0];
  for (int64_t a = 0; a < dec.size(0); a += 5) {
    auto r = dec[a];
    const float cx = r[0].item<float>(), cy = r[1].item<float>(), w = r[2].item<float>(), h = r[3].item<float>();
    eval::Detection d{cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2, 1.0f, 0};
    if (d.x1 <= c.cx && c.cx <= d.x2 && d.y1 <= c.cy && c.cy <= d.y2) continue;
    const geometry::PixelBox pb{d.x1, d.y1, d.x2, d.y2};
    const auto foot = geometry::foot_point(pb, c.camera());
    if (!geometry::foot_point_distance(pb, c.camera()) || foot.x() < 0 || foot.x() > 96 || foot.y() < 0 || foot.y() > 96)
      continue;
    // At initialisation the correction is exp(0): the distance is the prior,
    // computed in fp32 on the decoded (fp32) box, so it matches to float rounding.
    CHECK(r[6].item<double>() == Approx(geo.estimate_box(d, {96, 96})).epsilon(1e-3).margin(1e-3));
    ++on_prior;
  }
  CHECK(on_prior > 50);
}

TEST_CASE("a clone of a hybrid model keeps the prior's calibration: the bf16 training copy trains", "[geo_prior][precision]") {
  torch::manual_seed(0);
  const auto calib = square_calibration(0, 3, 96, 47.0, 49.5, /*level=*/true);
  model::Yolo net(tiny_options());
  net->set_geo_prior(engine::geo_prior_table(calib));
  auto copy = std::dynamic_pointer_cast<model::YoloImpl>(net->clone());
  REQUIRE(copy->geo_prior->ready());
  const auto a = net->geo_prior->named_buffers(), b = copy->geo_prior->named_buffers();
  REQUIRE(a.size() == b.size());
  for (const auto& kv : a) CHECK(torch::equal(kv.value(), b[kv.key()]));
  CHECK(a["lut"].data_ptr() != b["lut"].data_ptr());  // a copy, not shared storage
  net->eval();
  copy->eval();
  torch::NoGradGuard ng;
  auto x = torch::rand({1, 3, 96, 96});
  CHECK(torch::equal(net->forward(x).decoded, copy->forward(x).decoded));
  // The training copy (train.precision bf16 on the CPU) is such a clone: its
  // forward needs the calibration, and computes the prior in fp32.
  engine::LowPrecisionCopyOptions o;
  o.dtype = torch::kBFloat16;
  engine::LowPrecisionCopy lp(net, o);
  REQUIRE(lp.working()->geo_prior->ready());
  for (auto& buf : lp.working()->geo_prior->buffers()) CHECK(buf.scalar_type() == torch::kFloat);
  lp.working()->train();
  auto out = lp.working()->forward(x);
  for (const auto& l : out.levels) CHECK(torch::isfinite(l.to(torch::kFloat)).all().item<bool>());
}
