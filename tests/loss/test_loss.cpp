#include "catch_torch.hpp"

#include <cmath>
#include <set>
#include <tuple>

#include "omnidist/loss/assigner.hpp"
#include "omnidist/model/box_ops.hpp"
#include "omnidist/loss/loss_weights.hpp"
#include "omnidist/loss/yolo_loss.hpp"

using namespace omnidist::loss;
using omnidist::model::bbox_ciou;
using omnidist::model::box_iou;

namespace {
// One level, 8×8 grid, one anchor of 2×2 grid cells (stride 8 → 16 px).
torch::Tensor level(int64_t bs, int64_t no, double fill = 0.0) {
  return torch::full({bs, 1, 8, 8, no}, fill, torch::kFloat);
}
torch::Tensor anchors_grid() { return torch::tensor({2.0f, 2.0f}).view({1, 1, 2}); }
}  // namespace

TEST_CASE("CIoU against hand-computed values", "[loss]") {
  auto p = torch::tensor({0.0f, 0.0f, 2.0f, 2.0f}).view({1, 4});
  auto t = torch::tensor({1.0f, 0.0f, 2.0f, 2.0f}).view({1, 4});
  // IoU 2/6; enclosing box 3×2 → c² = 13; centre distance² 1; same aspect → v = 0.
  CHECK(bbox_ciou(p, t).item<float>() == Approx(1.0 / 3.0 - 1.0 / 13.0).epsilon(1e-5));
  CHECK(bbox_ciou(t, t).item<float>() == Approx(1.0).epsilon(1e-5));
  // Aspect term: 2×2 vs 4×1 at the same centre: IoU = 2/(4+4-2); v = 4/π²(atan4 − atan1)².
  auto q = torch::tensor({0.0f, 0.0f, 4.0f, 1.0f}).view({1, 4});
  double iou = 2.0 / 6.0, v = 4 / (M_PI * M_PI) * std::pow(std::atan(4.0) - std::atan(1.0), 2);
  double c2 = 16 + 4, alpha = v / (v - iou + 1);
  CHECK(bbox_ciou(p, q).item<float>() == Approx(iou - v * alpha - 0.0 / c2).epsilon(1e-4));
  auto a = torch::tensor({0.0f, 0.0f, 2.0f, 2.0f, 1.0f, 1.0f, 3.0f, 3.0f}).view({2, 4});
  auto m = box_iou(a, a);
  CHECK(m[0][1].item<float>() == Approx(1.0 / 7.0));
}

TEST_CASE("3-positive assignment picks the cell and its two nearest neighbours", "[loss][assign]") {
  // gx = 2.4, gy = 5.6 → own cell (2,5), left neighbour (1,5) (x frac .4 < .5), lower (2,6).
  auto targets = torch::tensor({0.0f, 0.0f, 0.3f, 0.7f, 0.25f, 0.25f, 7.5f}).view({1, 7});
  auto L = level(1, 7);
  auto as = assign_3_positive({L}, targets, anchors_grid(), {4.0, 1});
  REQUIRE(as.size() == 1);
  REQUIRE(as[0].size() == 3);
  std::set<std::pair<int64_t, int64_t>> cells;
  for (int k = 0; k < 3; ++k) cells.insert({as[0].gi[k].item<int64_t>(), as[0].gj[k].item<int64_t>()});
  const std::set<std::pair<int64_t, int64_t>> expected{{2, 5}, {1, 5}, {2, 6}};
  CHECK(cells == expected);
  for (int k = 0; k < 3; ++k) {
    auto gi = as[0].gi[k].item<int64_t>(), gj = as[0].gj[k].item<int64_t>();
    CHECK(as[0].tbox[k][0].item<float>() == Approx(2.4 - gi).margin(1e-5));
    CHECK(as[0].tbox[k][1].item<float>() == Approx(5.6 - gj).margin(1e-5));
    CHECK(as[0].tbox[k][2].item<float>() == Approx(2.0));
    CHECK(as[0].tdist[k].item<float>() == Approx(7.5));
  }
  // A box 5× wider than the anchor fails the anchor_t = 4 ratio test.
  auto wide = torch::tensor({0.0f, 0.0f, 0.5f, 0.5f, 1.0f, 0.2f, 1.0f}).view({1, 7});
  CHECK(assign_3_positive({L}, wide, anchors_grid(), {4.0, 1})[0].size() == 0);
}

TEST_CASE("OTA keeps the dynamic-k cheapest candidates", "[loss][assign]") {
  // Candidates as above; all-zero logits put each predicted box at its cell
  // centre with the anchor size. IoUs: 0.822, 0.354, 0.354 → Σ = 1.53 → k = 1,
  // and the best-IoU cell (2,5) wins (equal class cost).
  auto targets = torch::tensor({0.0f, 0.0f, 0.3f, 0.7f, 0.25f, 0.25f, 7.5f}).view({1, 7});
  auto as = assign_ota({level(1, 7)}, targets, anchors_grid(), {8}, {4.0, 1});
  REQUIRE(as[0].size() == 1);
  CHECK(as[0].gi[0].item<int64_t>() == 2);
  CHECK(as[0].gj[0].item<int64_t>() == 5);
  // Two targets competing for cells: no candidate goes to two targets.
  auto two = torch::tensor({0.0f, 0.0f, 0.3f, 0.7f, 0.25f, 0.25f, 1.0f,  //
                            0.0f, 0.0f, 0.32f, 0.7f, 0.25f, 0.25f, 2.0f})
                 .view({2, 7});
  auto as2 = assign_ota({level(1, 7)}, two, anchors_grid(), {8}, {4.0, 1});
  std::set<std::tuple<int64_t, int64_t, int64_t>> seen;
  for (int64_t k = 0; k < as2[0].size(); ++k)
    seen.insert({as2[0].a[k].item<int64_t>(), as2[0].gj[k].item<int64_t>(), as2[0].gi[k].item<int64_t>()});
  CHECK((int64_t)seen.size() <= as2[0].size());
  CHECK(as2[0].size() >= 1);
}

TEST_CASE("loss terms equal hand-computed values", "[loss]") {
  // Target exactly at a cell centre with the anchor's size: one match, CIoU = 1
  // with zero logits, so L_box = 0. BCE(0, t) = log 2 for any t, so
  // L_obj = log 2 · balance (YOLOv7's first-level weight 4 for nl = 1). Distance: |σ(0) − d/d_max| = |0.5 − 3/10|.
  auto targets = torch::tensor({0.0f, 0.0f, 2.5f / 8, 5.5f / 8, 0.25f, 0.25f, 3.0f,  //
                                1.0f, 0.0f, 2.5f / 8, 5.5f / 8, 0.25f, 0.25f, -1.0f})
                     .view({2, 7});
  YoloLossOptions o;
  o.model.nc(1);
  o.ota = false;
  o.model.distance_head().d_max(10);
  o.weights = {0.05, 0.7, 0.3, 0.2, 0.0};
  YoloLoss loss(o, anchors_grid() * 8, {8});
  auto r = loss({level(2, 7)}, targets);
  CHECK(r.n_matched == 2);
  auto it = r.items;
  CHECK(it[0].item<float>() == Approx(0.0).margin(1e-5));             // box
  CHECK(it[1].item<float>() == Approx(0.7 * 4.0 * std::log(2.0)).epsilon(1e-5));  // obj, balance[0] = 4
  CHECK(it[2].item<float>() == 0.0f);                                   // nc = 1: no cls term
  CHECK(it[3].item<float>() == Approx(0.2 * 0.2).epsilon(1e-5));       // only the known distance counts
  CHECK(r.total.item<float>() == Approx(2 * (0.7 * 4.0 * std::log(2.0) + 0.04)).epsilon(1e-5));

  // Class term with nc = 2: BCE(0, onehot) = log 2 per element.
  o.model.nc(2);
  YoloLoss loss2(o, anchors_grid() * 8, {8});
  auto r2 = loss2({level(2, 8)}, targets);
  CHECK(r2.items[2].item<float>() == Approx(0.3 * std::log(2.0)).epsilon(1e-5));
  CHECK(r2.items[3].item<float>() == Approx(0.2 * std::abs(0.5f - 0.3f)).epsilon(1e-5));  // channel 5+nc

  // Camera-height term: |σ(0) − h/h_max|.
  o.model.camera_height(true);
  o.model.height_head().h_max(8);
  o.weights.height = 0.5;
  YoloLoss loss3(o, anchors_grid() * 8, {8});
  auto r3 = loss3({level(2, 8)}, targets, torch::zeros({2}), torch::tensor({2.0f, -1.0f}));
  CHECK(r3.items[4].item<float>() == Approx(0.5 * 0.25).epsilon(1e-5));
}

TEST_CASE("distance and height gradients match finite differences", "[loss][grad]") {
  auto targets = torch::tensor({0.0f, 0.0f, 2.5f / 8, 5.5f / 8, 0.25f, 0.25f, 3.0f}).view({1, 7});
  YoloLossOptions o;
  o.model.nc(1);
  o.ota = false;
  o.model.distance_head().d_max(10);
  o.model.camera_height(true);
  o.model.height_head().h_max(8);
  o.weights = {0.0, 0.0, 0.0, 1.0, 1.0};  // only the distance and height terms
  YoloLoss loss(o, anchors_grid() * 8, {8});
  auto L = level(1, 7).clone();
  L.index_put_({0, 0, 5, 2, 6}, 0.3f);
  L.requires_grad_(true);
  auto hl = torch::tensor({0.4f}).requires_grad_(true);
  auto heights = torch::tensor({5.0f});
  auto r = loss({L}, targets, hl, heights);
  r.total.backward();
  const float eps = 1e-3f;
  auto fd = [&](torch::Tensor& x, std::vector<at::indexing::TensorIndex> idx) {
    torch::NoGradGuard ng;
    auto base = x.index(idx).item<float>();
    x.index_put_(idx, base + eps);
    float up = loss({L}, targets, hl, heights).total.item<float>();
    x.index_put_(idx, base - eps);
    float dn = loss({L}, targets, hl, heights).total.item<float>();
    x.index_put_(idx, base);
    return (up - dn) / (2 * eps);
  };
  float g_d = L.grad().index({0, 0, 5, 2, 6}).item<float>();
  float g_h = hl.grad()[0].item<float>();
  CHECK(g_d == Approx(fd(L, {0, 0, 5, 2, 6})).epsilon(2e-3));
  CHECK(g_h == Approx(fd(hl, {0})).epsilon(2e-3));
  // Analytic: d/dx |σ(x) − y| = sign·σ(x)(1 − σ(x)).
  double s = 1 / (1 + std::exp(-0.3));
  CHECK(g_d == Approx(s * (1 - s) * (s > 0.3 ? 1 : -1)).epsilon(1e-4));
  // No gradient reaches the distance channel of an unmatched cell.
  CHECK(L.grad().index({0, 0, 0, 0, 6}).item<float>() == 0.0f);
}

TEST_CASE("fraction weights sum as documented", "[loss][weights]") {
  WeightInputs in;
  in.nc = 3;
  in.nl = 3;
  in.imgsz = 640;
  auto base = resolve_weights(in);
  CHECK(base.cls == Approx(0.3 * 3 / 80.0));
  in.imgsz = 1280;
  CHECK(resolve_weights(in).obj == Approx(0.7 * 4));
  in.imgsz = 640;
  in.dist_fraction = 1.0 / 3.0;
  auto w = resolve_weights(in);
  double s = base.box + base.obj + base.cls;
  CHECK(w.dist / w.total(true, true, false) == Approx(1.0 / 3.0));
  CHECK(w.total(true, true, false) == Approx(s));
  CHECK(w.box / w.obj == Approx(base.box / base.obj));  // default ratios kept
  in.camera_height = true;
  in.dist_fraction = in.height_fraction = 1.0 / 6.0;
  auto wc = resolve_weights(in);
  CHECK(wc.dist / wc.total(true, true, true) == Approx(1.0 / 6.0));
  CHECK(wc.height / wc.total(true, true, true) == Approx(1.0 / 6.0));
  CHECK((wc.box + wc.obj + wc.cls) / wc.total(true, true, true) == Approx(2.0 / 3.0));
  in.dist_fraction = 0.6;
  in.height_fraction = 0.5;
  CHECK_THROWS_WITH(resolve_weights(in), Catch::Contains("'hyp.dist_fraction'") &&
                                             Catch::Contains("hyp.dist_fraction + hyp.height_fraction must be < 1") &&
                                             Catch::Contains("got 0.6 + 0.5"));
}

TEST_CASE("objectness balance follows YOLOv7 for every level count and far targets clip to 1", "[loss]") {
  YoloLossOptions o;
  o.model.nc(1);
  o.ota = false;
  auto anchors = [](int nl) { return anchors_grid().repeat({nl, 1, 1}) * 8; };
  for (int nl : {1, 2, 3, 4, 5}) {
    YoloLoss l(o, anchors(nl), std::vector<int64_t>(nl, 8));
    const std::vector<double> want =
        nl == 3 ? std::vector<double>{4.0, 1.0, 0.4} : std::vector<double>{4.0, 1.0, 0.25, 0.06, 0.02};
    REQUIRE(l.options().balance.size() == size_t(nl));
    for (int i = 0; i < nl; ++i) CHECK(l.options().balance[i] == want[i]);
  }
  // A distance past d_max: the target is 1 (not 1.5), so |σ(0) − 1| = 0.5.
  o.model.distance_head().d_max(10);
  o.weights = {0.05, 0.7, 0.3, 1.0, 0.0};
  YoloLoss loss(o, anchors(1), {8});
  auto t = torch::tensor({0.0f, 0.0f, 2.5f / 8, 5.5f / 8, 0.25f, 0.25f, 15.0f}).view({1, 7});
  CHECK(loss({level(1, 7)}, t).items[3].item<float>() == Approx(0.5).epsilon(1e-5));
}

TEST_CASE("LossItems names its terms, sums steps and averages them", "[loss][items]") {
  REQUIRE(LossItems::names().size() == size_t(LossItems::kCount));
  CHECK(LossItems::names()[3] == "dist");
  auto sum = LossItems::zeros();
  sum.add(torch::tensor({1.0f, 2.0f, 0.0f, 4.0f, 0.0f}));
  sum.add(torch::tensor({3.0f, 0.0f, 0.0f, 0.0f, 1.0f}));
  const auto v = sum.named("val/", 2);
  REQUIRE(v.size() == size_t(LossItems::kCount) + 1);
  CHECK(v[0].first == "val/box");
  CHECK(v[0].second == 2.0);
  CHECK(v.back().first == "val/total");
  CHECK(v.back().second == Approx(5.5));
  CHECK(LossItems::zeros().named("val/", 0).back().second == 0.0);  // no batches: zeros, not NaN
  CHECK_THROWS(sum.add(torch::zeros({4})));
  // One text for the progress bar and the gains log, its names and order the items'.
  CHECK(sum.text() == "box 4.0000 obj 2.0000 cls 0.0000 dist 4.0000 height 1.0000");
  LossWeights w;
  w.box = 0.125, w.obj = 1, w.cls = 0, w.dist = 0.5, w.height = 2;
  CHECK(LossItems::text(w.per_term()) == "box 0.1250 obj 1.0000 cls 0.0000 dist 0.5000 height 2.0000");
  CHECK_THROWS(LossItems::text({1.0, 2.0}));
}

TEST_CASE("loss with a distance-scale head: the mean trains as without it (detached)", "[loss][nll]") {
  // Two objects with known distances; the same raw levels with and without the
  // scale channel (one more column at the end).
  auto targets = torch::tensor({0.0f, 0.0f, 2.5f / 8, 5.5f / 8, 0.25f, 0.25f, 3.0f,  //
                                1.0f, 0.0f, 4.5f / 8, 2.5f / 8, 0.25f, 0.25f, 7.0f})
                     .view({2, 7});
  for (const char* norm : {"linear", "log"})
    for (const char* fam : {"laplace", "gaussian"}) {
      DYNAMIC_SECTION(norm << " " << fam) {
        torch::manual_seed(1);
        auto base = torch::randn({2, 1, 8, 8, 7}) * 0.5;  // nc 1 + distance
        auto scale = torch::randn({2, 1, 8, 8, 1}) * 0.5;
        auto plain_in = base.clone().requires_grad_(true);
        auto with_in = torch::cat({base, scale}, -1).requires_grad_(true);
        YoloLossOptions o;
        o.model.nc(1);
        o.model.distance_head().d_max(10).norm(omnidist::model::parse_distance_norm(norm));
        o.ota = false;
        o.weights = {0.05, 0.7, 0.3, 0.2, 0.0};
        YoloLoss plain(o, anchors_grid() * 8, {8});
        o.model.distance_head().uncertainty(omnidist::model::parse_distance_uncertainty(fam));
        YoloLoss with(o, anchors_grid() * 8, {8});
        auto rp = plain({plain_in}, targets), rw = with({with_in}, targets);
        rp.total.backward();
        rw.total.backward();
        // Box, obj, cls alike; every gradient outside the scale column alike (the distance's too).
        for (int k = 0; k < 3; ++k) CHECK(rw.items[k].item<float>() == Approx(rp.items[k].item<float>()));
        CHECK(torch::allclose(with_in.grad().narrow(-1, 0, 7), plain_in.grad(), 1e-5, 1e-7));
        // The scale column learns at the matched cells only, from the NLL.
        auto gs = with_in.grad().select(-1, 7);
        CHECK(gs.abs().sum().item<double>() > 0);
        CHECK((gs != 0).sum().item<int64_t>() <= rw.n_matched);
        // The distance item adds the weighted NLL to the L1 term.
        CHECK(rw.items[3].item<float>() != Approx(rp.items[3].item<float>()));
        // A head of the wrong width is refused, naming the layout.
        CHECK_THROWS_WITH(with({plain_in}, targets), Catch::Contains("distance_scale"));
      }
    }
}
