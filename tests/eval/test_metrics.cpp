// Metric tests against hand-worked examples (docs/metrics.md).
#include <catch2/catch.hpp>

#include <cmath>

#include "omnidist/core/error.hpp"
#include "omnidist/eval/ap.hpp"
#include "omnidist/eval/matching.hpp"
#include "omnidist/eval/metrics.hpp"

using namespace omnidist::eval;

namespace {

GroundTruth gt(int cls, float x, float y, float d = -1) { return GroundTruth{cls, x, y, x + 10, y + 10, d}; }
Detection det(int cls, float x, float y, float score, float d = -1) {
  return Detection{x, y, x + 10, y + 10, score, cls, d};
}
std::vector<std::vector<bool>> rows(std::vector<int> flags, size_t nt = 10) {
  std::vector<std::vector<bool>> t;
  for (int f : flags) t.emplace_back(nt, f != 0);
  return t;
}

}  // namespace

TEST_CASE("np_interp follows numpy, including repeated abscissae") {
  const std::vector<double> xp{0, 0.25, 0.25, 0.5}, fp{1, 1, 0.75, 0.5};
  CHECK(np_interp(-1, xp, fp, 7, 9) == 7);
  CHECK(np_interp(2, xp, fp, 7, 9) == 9);
  CHECK(np_interp(0.25, xp, fp, 7, 9) == 0.75);  // last of the run
  CHECK(np_interp(0.125, xp, fp, 7, 9) == 1);
  CHECK(np_interp(0.375, xp, fp, 7, 9) == Approx(0.625));
  CHECK(np_interp(0.5, xp, fp, 7, 9) == 0.5);
  CHECK(trapz({1, 1, 0}, {0, 0.5, 1}) == Approx(0.75));
}

TEST_CASE("AP of a known PR curve (TP FP TP TP FP, 4 ground truths)") {
  // recall    .25 .25 .50 .75 .75     envelope of [1, p..., 0]: 1 1 .75 .75 .75 .6 0
  // precision 1   .5  .667 .75 .6     101-point trapezoid: .24 + .00875 + .3675 + .00675 + .003
  const std::vector<double> rec{.25, .25, .5, .75, .75}, prec{1, .5, 2.0 / 3, .75, .6};
  std::vector<double> mrec, mpre;
  CHECK(compute_ap(rec, prec, &mrec, &mpre) == Approx(0.626).margin(1e-12));
  REQUIRE(mpre.size() == 7);
  CHECK(mpre[2] == Approx(0.75));
  CHECK(mrec.back() == Approx(0.76));

  auto r = ap_per_class(rows({1, 0, 1, 1, 0}), {.9, .8, .7, .6, .5}, {0, 0, 0, 0, 0}, {0, 0, 0, 0});
  REQUIRE(r.classes.size() == 1);
  CHECK(r.classes[0].ap[0] == Approx(0.626).margin(1e-12));
  CHECK(r.map50_95 == Approx(0.626).margin(1e-12));
  // Max mean F1 at the grid point just below conf .6: k = 599 of linspace(0, 1, 1000);
  // recall .75 there, precision interpolated between .75 (conf .6) and .6 (conf .5).
  CHECK(r.best_index == 599);
  CHECK(r.best_conf == Approx(599.0 / 999));
  CHECK(r.mr == Approx(0.75));
  CHECK(r.mp == Approx(0.75 - 0.15 * (0.6 - 599.0 / 999) / 0.1).epsilon(1e-9));
}

TEST_CASE("Input order does not matter: detections are sorted by confidence") {
  auto a = ap_per_class(rows({1, 0, 1, 1, 0}), {.9, .8, .7, .6, .5}, {0, 0, 0, 0, 0}, {0, 0, 0, 0});
  auto b = ap_per_class(rows({0, 1, 1, 0, 1}), {.5, .6, .7, .8, .9}, {0, 0, 0, 0, 0}, {0, 0, 0, 0});
  CHECK(a.map50 == b.map50);
  CHECK(a.mp == b.mp);
}

TEST_CASE("Matching: YOLOv7's rule (by score, best IoU, each ground truth once)") {
  const auto thr = coco_iou_thresholds();
  REQUIRE(thr.size() == 10);
  CHECK(thr[9] == Approx(0.95));
  // One ground truth [0,10]²; A (score .9) overlaps it with IoU 0.58, B (.8) with IoU 1.
  std::vector<GroundTruth> g{GroundTruth{0, 0, 0, 10, 10, -1}};
  Detection a{0, 0, 10, 5.8f, 0.9f, 0};  // IoU 0.58
  Detection b{0, 0, 10, 10, 0.8f, 0};
  auto m = match_image({b, a}, g, thr, 0.5);  // given out of order: still A first
  CHECK(m.gt[1] == 0);
  CHECK(m.gt[0] == -1);  // the duplicate at the taken ground truth is a false positive
  CHECK(m.iou[1] == Approx(0.58));
  // IoU 0.58 > 0.5, 0.55 but not > 0.6.
  CHECK(m.tp[1][0]);
  CHECK(m.tp[1][1]);
  CHECK_FALSE(m.tp[1][2]);
  for (bool f : m.tp[0]) CHECK_FALSE(f);

  // Other class never matches; IoU of exactly 0.5 does not pair.
  Detection c{0, 0, 10, 10, 0.95f, 1};
  Detection half{0, 0, 10, 5, 0.5f, 0};
  auto m2 = match_image({c, half}, g, thr, 0.5);
  CHECK(m2.gt[0] == -1);
  CHECK(m2.gt[1] == -1);
}

TEST_CASE("Duplicates at one ground truth") {
  MetricsOptions o;
  o.names = {"a"};
  MetricsEvaluator ev(o);
  ev.process({"i0", "", {det(0, 0, 0, .9f), det(0, 0, 0, .8f)}, {gt(0, 0, 0)}});
  auto r = ev.evaluate();
  // recall 1 1, precision 1 .5: envelope 1 1 .5 0 over recall 0 1 1 1.01 →
  // 1 at the 100 points below recall 1, .5 at recall 1: .99 + (1 + .5)/2·.01.
  CHECK(r.overall.map50 == Approx(0.9975));
  CHECK(r.overall.map50_95 == Approx(0.9975));
  CHECK(r.overall.n_pred == 2);
  CHECK(r.pairs.size() == 1);
}

TEST_CASE("A class with no predictions and a prediction with no ground truth") {
  MetricsOptions o;
  o.names = {"a", "b", "c"};
  MetricsEvaluator ev(o);
  // class a: found exactly; class b: ground truth, never predicted; class c:
  // predicted where it has no ground truth (not scored: YOLOv7 scores the
  // classes of the targets only).
  ev.process({"i0", "", {det(0, 0, 0, .9f), det(2, 50, 50, .7f)}, {gt(0, 0, 0), gt(1, 20, 20)}});
  auto r = ev.evaluate();
  REQUIRE(r.overall.per_class.size() == 3);
  const auto& a = r.overall.per_class[0];
  const auto& b = r.overall.per_class[1];
  const auto& c = r.overall.per_class[2];
  CHECK(a.map50 == Approx(1.0));
  CHECK(a.precision == Approx(1.0));
  CHECK(a.recall == Approx(1.0));
  CHECK(b.scored);
  CHECK(b.map50 == 0);
  CHECK(b.recall == 0);
  CHECK_FALSE(c.scored);
  CHECK(c.n_pred == 1);
  CHECK(c.n_gt == 0);
  CHECK(r.overall.map50 == Approx(0.5));
  CHECK(r.overall.map50_95 == Approx(0.5));
  CHECK(r.overall.precision == Approx(0.5));
  CHECK(r.overall.recall == Approx(0.5));

  // A false positive of class a on a background image, scored above the hit:
  // recall 0 1, precision 0 .5 → envelope .5 on [0, 1]: AP .5.
  ev.process({"bg", "", {det(0, 80, 80, .95f)}, {}});
  r = ev.evaluate();
  CHECK(r.overall.per_class[0].map50 == Approx(0.5));
  CHECK(r.overall.n_images == 2);
}

TEST_CASE("Nothing detected: everything is zero") {
  MetricsOptions o;
  o.names = {"a"};
  MetricsEvaluator ev(o);
  ev.process({"i0", "", {det(0, 200, 200, .9f)}, {gt(0, 0, 0, 5)}});
  auto r = ev.evaluate();
  CHECK(r.overall.map50 == 0);
  CHECK(r.overall.precision == 0);
  CHECK(r.overall.distance.n_matched == 0);
  CHECK(std::isnan(r.overall.distance.abs_err));
  CHECK(r.overall.distance.n_gt == 1);
}

TEST_CASE("Multi-class: classes are matched and scored separately") {
  MetricsOptions o;
  o.names = {"a", "b"};
  MetricsEvaluator ev(o);
  // Both boxes at the same place; the class-b detection sits on the class-a
  // box too but may only take the class-b ground truth.
  ev.process({"i0", "", {det(1, 0, 0, .9f), det(0, 0, 0, .3f)}, {gt(0, 0, 0), gt(1, 0, 0)}});
  ev.process({"i1", "", {det(1, 0, 0, .8f)}, {gt(0, 0, 0)}});  // wrong class: FP for b, a missed
  auto r = ev.evaluate();
  const auto& a = r.overall.per_class[0];
  const auto& b = r.overall.per_class[1];
  // a: 2 ground truths, one TP (recall .5, precision 1): envelope 1 up to .5,
  // then 1→0 between recall .5 and .51: .5 + .01·.5 = 0.505.
  CHECK(a.map50 == Approx(0.505));
  CHECK(a.n_gt == 2);
  // b: one ground truth, TP .9 then FP .8: recall 1 1, precision 1 .5 → .9975.
  CHECK(b.map50 == Approx(0.9975));
  CHECK(r.overall.map50 == Approx((0.505 + 0.9975) / 2));
}

TEST_CASE("Every distance error on a three-object example") {
  MetricsOptions o;
  o.names = {"a"};
  o.distance_bins = {0, 10, 20};
  MetricsEvaluator ev(o);
  // d: 10, 20, 5 (+ one unknown); d̂: 12, 15, 5; scores .9, .5, .1.
  ev.process({"i0",
              "",
              {det(0, 0, 0, .9f, 12), det(0, 20, 0, .5f, 15), det(0, 40, 0, .1f, 5), det(0, 60, 0, .4f, 3),
               det(0, 90, 90, .6f, 7)},
              {gt(0, 0, 0, 10), gt(0, 20, 0, 20), gt(0, 40, 0, 5), gt(0, 60, 0, -1)}});
  auto r = ev.evaluate();
  const auto& e = r.overall.distance;
  CHECK(e.n_matched == 3);  // the pair with unknown d is matched but not scored; the FP is no pair
  CHECK(r.pairs.size() == 4);
  CHECK(e.n_gt == 3);
  CHECK(e.abs_err == Approx((2.0 + 5.0 + 0.0) / 3));
  CHECK(e.cw_abs_err == Approx((.9 * 2 + .5 * 5 + .1 * 0) / 1.5));
  CHECK(e.w_err == Approx((.9 * 2 / 10 + .5 * 5 / 20 + 0.0) / 1.5));
  CHECK(e.mean_d == Approx(35.0 / 3));
  CHECK(e.mean_d_hat == Approx(32.0 / 3));
  // Bins [0,10) and [10,20]: d = 10 goes up, d = 20 is the last edge.
  REQUIRE(r.overall.per_bin.size() == 2);
  CHECK(r.overall.per_bin[0].label == "0-10");
  CHECK(r.overall.per_bin[0].distance.n_matched == 1);
  CHECK(r.overall.per_bin[0].distance.abs_err == Approx(0));
  CHECK(r.overall.per_bin[0].distance.n_gt == 1);
  CHECK(r.overall.per_bin[1].distance.n_matched == 2);
  CHECK(r.overall.per_bin[1].distance.abs_err == Approx(3.5));
  CHECK(r.overall.per_bin[1].distance.cw_abs_err == Approx((.9 * 2 + .5 * 5) / 1.4));
  CHECK(r.overall.per_class[0].distance.abs_err == Approx(e.abs_err));
}

TEST_CASE("w_err leaves out ground truths at distance 0 and estimates < 0 are not scored") {
  std::vector<MatchedPair> p(3);
  p[0].d = 0, p[0].d_hat = 1, p[0].score = 1;
  p[1].d = 4, p[1].d_hat = 5, p[1].score = 1;
  p[2].d = 4, p[2].d_hat = -1, p[2].score = 1;
  auto e = distance_errors(p);
  CHECK(e.n_matched == 2);
  CHECK(e.n_relative == 1);
  CHECK(e.abs_err == Approx(1));
  CHECK(e.w_err == Approx(0.25));
}

TEST_CASE("Distance bin edges") {
  const std::vector<double> ulm{0, 4, 8, 12};
  CHECK(distance_bin(0, ulm) == 0);
  CHECK(distance_bin(3.999, ulm) == 0);
  CHECK(distance_bin(4, ulm) == 1);  // inner edge: upper bin
  CHECK(distance_bin(8, ulm) == 2);
  CHECK(distance_bin(12, ulm) == 2);  // last edge: last bin
  CHECK(distance_bin(12.01, ulm) == -1);
  CHECK(distance_bin(-1, ulm) == -1);
  auto loaf = resolve_distance_bins({}, 36);
  REQUIRE(loaf.size() == 6);
  CHECK(loaf[1] == Approx(7.2));
  CHECK(loaf[5] == 36);
  CHECK(bin_label(ulm, 1) == "4-8");
  CHECK_THROWS_WITH(resolve_distance_bins({0, 5, 5}, 36), Catch::Contains("eval.distance_bins"));
  CHECK_THROWS_AS(resolve_distance_bins({}, 0), omnidist::ConfigError);
  CHECK(resolve_distance_bins({0, 100, 200, 300}, 1).size() == 4);
  CHECK(paper_distance_bins("ulm") == ulm);
  CHECK(paper_distance_bins("boat").back() == 300);
  CHECK(paper_distance_bins("loaf")[1] == Approx(loaf[1]));
  CHECK(paper_distance_bins("other").empty());
}

TEST_CASE("Grouping by condition") {
  MetricsOptions o;
  o.names = {"boat"};
  o.grouped = true;
  MetricsEvaluator ev(o);
  ev.process({"s0", "steady", {det(0, 0, 0, .9f, 100)}, {gt(0, 0, 0, 110)}});
  ev.process({"s1", "steady", {det(0, 0, 0, .9f, 50)}, {gt(0, 0, 0, 50)}});
  ev.process({"d0", "dynamic", {det(0, 0, 0, .9f, 130), det(0, 50, 50, .95f, 1)}, {gt(0, 0, 0, 100)}});
  ev.process({"x", "", {}, {gt(0, 0, 0, 10)}});
  auto r = ev.evaluate();
  REQUIRE(r.groups.size() == 3);
  CHECK(r.groups.at("steady").distance.abs_err == Approx(5));
  CHECK(r.groups.at("steady").n_images == 2);
  CHECK(r.groups.at("steady").map50 == Approx(1));
  CHECK(r.groups.at("dynamic").distance.abs_err == Approx(30));
  CHECK(r.groups.at("dynamic").map50 == Approx(0.5));  // FP above the hit
  CHECK(r.groups.at("unknown").distance.n_gt == 1);
  CHECK(r.overall.distance.abs_err == Approx(40.0 / 3));
  CHECK(r.pairs[0].group == "steady");
}

TEST_CASE("Out-of-range classes are refused naming the image") {
  MetricsOptions o;
  o.names = {"a"};
  MetricsEvaluator ev(o);
  CHECK_THROWS_WITH(ev.process({"img7", "", {det(3, 0, 0, .5f)}, {}}), Catch::Contains("img7"));
}

TEST_CASE("ap_per_class agrees with YOLOv7's numpy code on a mixed example") {
  // Expected values from utils/metrics.py's ap_per_class (numpy 1.24) run on
  // the same arrays: 14 detections over 3 classes, 11 ground truths.
  const std::vector<double> conf{.17, .5, .59, .08, .18, .89, .11, .17, .9, .61, .38, .51, .65, .3};
  const std::vector<int> pred_cls{2, 0, 1, 2, 0, 2, 1, 1, 2, 2, 2, 1, 2, 2};
  const std::vector<int> ones{0, 0, 3, 0, 5, 0, 8, 9, 0, 0, 0, 0, 9, 3};  // leading thresholds passed
  std::vector<std::vector<bool>> tp;
  for (int k : ones) {
    std::vector<bool> row(10, false);
    for (int t = 0; t < k; ++t) row[t] = true;
    tp.push_back(row);
  }
  const std::vector<int> target_cls{0, 0, 0, 1, 1, 1, 2, 2, 2, 2, 2};
  auto r = ap_per_class(tp, conf, pred_cls, target_cls);
  REQUIRE(r.classes.size() == 3);
  CHECK(r.best_conf == Approx(0.109109109109).epsilon(1e-9));
  CHECK(r.mp == Approx(0.503850411258).epsilon(1e-9));
  CHECK(r.mr == Approx(0.577777777778).epsilon(1e-9));
  CHECK(r.map50 == Approx(0.379027777778).epsilon(1e-9));
  CHECK(r.map50_95 == Approx(0.197958333333).epsilon(1e-9));
  CHECK(r.classes[0].ap[0] == Approx(0.16916666666666666).epsilon(1e-9));
  CHECK(r.classes[1].ap[0] == Approx(0.83375).epsilon(1e-9));
  CHECK(r.classes[2].precision == Approx(0.261551233773456).epsilon(1e-9));
  CHECK(r.classes[2].recall == Approx(0.4).epsilon(1e-9));
}
