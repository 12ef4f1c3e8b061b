// CLEAR, Identity and HOTA on small sequences whose figures are worked out by
// hand below (TrackEval's definitions: trackeval/metrics/clear.py,
// identity.py, hota.py). Boxes are 10 × 10 squares on one row: a tracker box
// on its gt box has IoU 1, one shifted by 2.5 px IoU 75 / 125 = 0.6, and boxes
// 100 px apart IoU 0.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "omnidist/core/error.hpp"
#include "omnidist/track/mot_metrics.hpp"

using namespace omnidist::track;

namespace {

MotBox box(int frame, int id, float x) {
  MotBox b;
  b.frame = frame;
  b.id = id;
  b.x = x;
  b.w = b.h = 10;
  return b;
}

void check_every_alpha(const std::vector<double>& v, double expected) {
  REQUIRE(v.size() == 19);
  for (double x : v) CHECK(x == Approx(expected));
}

/// α ≤ 0.60 (12 values, 0.60 included: TrackEval compares IoU ≥ α − eps and
/// arange's 0.6000000000000001 would otherwise exclude it) take the first
/// value, α ≥ 0.65 (7 values) the second.
void check_split_at_06(const std::vector<double>& v, double low, double high) {
  REQUIRE(v.size() == 19);
  for (int a = 0; a < 19; ++a) CHECK(v[a] == Approx(a < 12 ? low : high));
}

/// Two gt tracks over four frames: gt 1 at x = 0, gt 2 at x = 100. Tracker 10
/// follows gt 1 throughout; gt 2 is tracker 20 in frames 1–2 and tracker 30
/// in frames 3–4 (one identity switch); tracker 40 in frame 2 is on nothing.
MotSequence switch_and_false_positive() {
  MotSequence s;
  s.frames = 4;
  for (int f = 1; f <= 4; ++f) {
    s.gt.push_back(box(f, 1, 0));
    s.gt.push_back(box(f, 2, 100));
    s.tracks.push_back(box(f, 10, 0));
    s.tracks.push_back(box(f, f <= 2 ? 20 : 30, 100));
  }
  s.tracks.push_back(box(2, 40, 500));
  return s;
}

/// One gt track over two frames, one tracker track with the same boxes in
/// frame 1 (IoU 1) and shifted by 2.5 px in frame 2 (IoU 0.6).
MotSequence iou_one_then_06() {
  MotSequence s;
  s.frames = 2;
  s.gt = {box(1, 1, 0), box(2, 1, 0)};
  s.tracks = {box(1, 5, 0), box(2, 5, 2.5f)};
  return s;
}

}  // namespace

TEST_CASE("MOT metrics: an identity switch and a false positive, worked by hand", "[track][mot]") {
  const MotMetrics m = evaluate_mot(switch_and_false_positive());
  // CLEAR: every gt box is matched with IoU 1: TP = 8, FN = 0; tracker 40 is
  // FP = 1; gt 2 goes from tracker 20 to 30 in frame 3: IDSW = 1.
  // MOTA = (8 − 1 − 1) / 8 = 0.75, MOTP = 1. Both gt tracked in 4/4 frames:
  // MT = 2; neither is lost and picked up again: Frag = 0.
  CHECK(m.clear.tp == 8);
  CHECK(m.clear.fn == 0);
  CHECK(m.clear.fp == 1);
  CHECK(m.clear.idsw == 1);
  CHECK(m.clear.gt == 8);
  CHECK(m.clear.mota == Approx(0.75));
  CHECK(m.clear.motp == Approx(1.0));
  CHECK(m.clear.mt == 2);
  CHECK(m.clear.pt == 0);
  CHECK(m.clear.ml == 0);
  CHECK(m.clear.frag == 0);
  // Identity: frames together: (1,10) 4, (2,20) 2, (2,30) 2. Best bijection
  // 1↔10, 2↔20 (or 30): IDTP = 6, IDFN = 8 − 6 = 2, IDFP = 9 − 6 = 3.
  // IDF1 = 6 / (6 + 1.5 + 1) = 6 / 8.5; IDP = 6/9, IDR = 6/8.
  CHECK(m.identity.idtp == 6);
  CHECK(m.identity.idfn == 2);
  CHECK(m.identity.idfp == 3);
  CHECK(m.identity.idf1 == Approx(6.0 / 8.5));
  CHECK(m.identity.idp == Approx(6.0 / 9.0));
  CHECK(m.identity.idr == Approx(0.75));
  // HOTA: IoUs are 1 or 0, so every α sees the same: TP = 8, FN = 0, FP = 1,
  // DetA = 8/9. Pairs: (1,10) TPA 4 of |gt| 4, |tr| 4 → 4 / (4 + 4 − 4) = 1;
  // (2,20) and (2,30) TPA 2 of |gt| 4, |tr| 2 → 2 / (4 + 2 − 2) = 0.5 each.
  // AssA = (4·1 + 2·0.5 + 2·0.5) / 8 = 0.75; HOTA = √(8/9 · 0.75) = √(2/3).
  check_every_alpha(m.hota.deta_alpha, 8.0 / 9.0);
  check_every_alpha(m.hota.assa_alpha, 0.75);
  check_every_alpha(m.hota.hota_alpha, std::sqrt(2.0 / 3.0));
  CHECK(m.hota.hota == Approx(std::sqrt(2.0 / 3.0)));
  CHECK(m.hota.deta == Approx(8.0 / 9.0));
  CHECK(m.hota.assa == Approx(0.75));
  CHECK(m.hota.loca == Approx(1.0));
  REQUIRE(m.hota.alphas.size() == 19);
  CHECK(m.hota.alphas.front() == Approx(0.05));
  CHECK(m.hota.alphas.back() == Approx(0.95));
}

TEST_CASE("MOT metrics: IoU 0.6 is a match for α up to 0.60 only", "[track][mot]") {
  const MotMetrics m = evaluate_mot(iou_one_then_06());
  // CLEAR at 0.5: both frames matched, MOTA = 1, MOTP = (1 + 0.6) / 2 = 0.8; IDF1 = 1.
  CHECK(m.clear.tp == 2);
  CHECK(m.clear.mota == Approx(1.0));
  CHECK(m.clear.motp == Approx(0.8));
  CHECK(m.identity.idf1 == Approx(1.0));
  // α ≤ 0.60: TP = 2, DetA = 1, AssA = 2 / (2 + 2 − 2) = 1, HOTA = 1, LocA = 0.8.
  // α ≥ 0.65: frame 2 is an FN and an FP: TP = 1, FN = 1, FP = 1, DetA = 1/3;
  //   TPA = 1 → 1 / (2 + 2 − 1) = 1/3 = AssA; HOTA = √(1/9) = 1/3; LocA = 1.
  // HOTA = (12 · 1 + 7 · 1/3) / 19 = 43/57; DetA = AssA = 43/57;
  // LocA = (12 · 0.8 + 7 · 1) / 19 = 16.6 / 19.
  check_split_at_06(m.hota.deta_alpha, 1.0, 1.0 / 3.0);
  check_split_at_06(m.hota.assa_alpha, 1.0, 1.0 / 3.0);
  check_split_at_06(m.hota.hota_alpha, 1.0, 1.0 / 3.0);
  CHECK(m.hota.hota == Approx(43.0 / 57.0));
  CHECK(m.hota.deta == Approx(43.0 / 57.0));
  CHECK(m.hota.assa == Approx(43.0 / 57.0));
  CHECK(m.hota.loca == Approx(16.6 / 19.0));
}

TEST_CASE("MOT metrics: CLEAR keeps last frame's pair and HOTA matches once, then thresholds", "[track][mot]") {
  // gt 1 at x = 0 in frames 1–2. Tracker 5 is on it in frame 1 (IoU 1) and
  // shifted in frame 2 (IoU 0.6); tracker 6 is on it in frame 2 (IoU 1).
  MotSequence s;
  s.gt = {box(1, 1, 0), box(2, 1, 0)};
  s.tracks = {box(1, 5, 0), box(2, 5, 2.5f), box(2, 6, 0)};
  const MotMetrics m = evaluate_mot(s);  // frames = 0: up to the last box's frame
  // CLEAR: in frame 2 the pair (1,5) scores 1000 + 0.6 against 1 for (1,6):
  // no IDSW; TP = 2, FP = 1; MOTA = (2 − 1) / 2 = 0.5; MOTP = 0.8.
  CHECK(m.clear.idsw == 0);
  CHECK(m.clear.tp == 2);
  CHECK(m.clear.fp == 1);
  CHECK(m.clear.mota == Approx(0.5));
  CHECK(m.clear.motp == Approx(0.8));
  // Identity: together (1,5) 2, (1,6) 1: IDTP = 2, IDFP = 1, IDFN = 0, IDF1 = 2 / 2.5.
  CHECK(m.identity.idtp == 2);
  CHECK(m.identity.idfp == 1);
  CHECK(m.identity.idfn == 0);
  CHECK(m.identity.idf1 == Approx(0.8));
  // HOTA's global alignment: frame 1 adds 1 to (1,5); frame 2 normalises each
  // IoU by row sum + column sum − itself: (1,5) 0.6 / (1.6 + 0.6 − 0.6) =
  // 0.375, (1,6) 1 / (1.6 + 1 − 1) = 0.625. A(1,5) = 1.375 / (2 + 2 − 1.375)
  // = 0.524, A(1,6) = 0.625 / (2 + 1 − 0.625) = 0.263. Frame 2's scores:
  // 0.524 · 0.6 = 0.314 > 0.263 · 1, so gt 1 takes tracker 5 for every α.
  // α ≤ 0.60: TP 2, FN 0, FP 1: DetA = 2/3; AssA = 2 / (2 + 2 − 2) = 1.
  // α ≥ 0.65: (1,5) in frame 2 falls under α and gt 1 is not re-matched to 6:
  //   TP 1, FN 1, FP 2: DetA = 1/4; AssA = 1 / (2 + 2 − 1) = 1/3; HOTA = √(1/12).
  check_split_at_06(m.hota.deta_alpha, 2.0 / 3.0, 0.25);
  check_split_at_06(m.hota.assa_alpha, 1.0, 1.0 / 3.0);
  CHECK(m.hota.hota == Approx((12 * std::sqrt(2.0 / 3.0) + 7 * std::sqrt(1.0 / 12.0)) / 19));
}

TEST_CASE("MOT metrics: MT / PT / ML at their bounds, Frag", "[track][mot]") {
  // gt 1 (x 0) frames 1–10, tracker 7 on it except frames 4–5: 8/10 = 0.8 is
  //   not > 0.8 → PT; picked up in frames 1 and 6 → Frag 1; same id → no IDSW.
  // gt 2 (x 100) frames 1–10, tracker 8 throughout → MT.
  // gt 3 (x 200) frames 1–5, tracker 9 in frame 1 only: 1/5 = 0.2 ≥ 0.2 → PT.
  // gt 4 (x 300) frames 1–5, never tracked → ML.
  MotSequence s;
  s.frames = 10;
  for (int f = 1; f <= 10; ++f) {
    s.gt.push_back(box(f, 1, 0));
    s.gt.push_back(box(f, 2, 100));
    if (f <= 5) s.gt.push_back(box(f, 3, 200));
    if (f <= 5) s.gt.push_back(box(f, 4, 300));
    if (f <= 3 || f >= 6) s.tracks.push_back(box(f, 7, 0));
    s.tracks.push_back(box(f, 8, 100));
    if (f == 1) s.tracks.push_back(box(f, 9, 200));
  }
  const MotMetrics m = evaluate_mot(s);
  CHECK(m.clear.mt == 1);
  CHECK(m.clear.pt == 2);
  CHECK(m.clear.ml == 1);
  CHECK(m.clear.frag == 1);
  CHECK(m.clear.idsw == 0);
  // TP = 8 + 10 + 1 = 19 of GT = 30, FP = 0: MOTA = 19/30.
  CHECK(m.clear.tp == 19);
  CHECK(m.clear.gt == 30);
  CHECK(m.clear.fn == 11);
  CHECK(m.clear.mota == Approx(19.0 / 30.0));
  // IDTP = 19, IDFN = 11, IDFP = 0: IDF1 = 19 / (19 + 5.5).
  CHECK(m.identity.idf1 == Approx(19.0 / 24.5));
}

TEST_CASE("MOT metrics: perfect tracking scores 1, empty output 0", "[track][mot]") {
  MotSequence s;
  s.frames = 6;
  for (int f = 1; f <= 6; ++f) {
    s.gt.push_back(box(f, 1, 0));
    if (f >= 2 && f <= 4) s.gt.push_back(box(f, 2, 100));
    if (f != 3) s.gt.push_back(box(f, 3, 200));  // a gap: absent, not missed
  }
  for (MotBox b : s.gt) {
    b.id += 100;  // ids need not agree, only be consistent
    s.tracks.push_back(b);
  }
  const MotMetrics m = evaluate_mot(s);
  CHECK(m.clear.mota == Approx(1.0));
  CHECK(m.clear.motp == Approx(1.0));
  CHECK(m.clear.mt == 3);
  CHECK(m.identity.idf1 == Approx(1.0));
  CHECK(m.hota.hota == Approx(1.0));
  CHECK(m.hota.deta == Approx(1.0));
  CHECK(m.hota.assa == Approx(1.0));
  CHECK(m.hota.loca == Approx(1.0));

  // No tracker output: FN = every gt box (14), ML = every gt id, all scores 0
  // (TrackEval's early return; LocA is 1 by convention).
  s.tracks.clear();
  const MotMetrics e = evaluate_mot(s);
  CHECK(e.clear.fn == 14);
  CHECK(e.clear.tp == 0);
  CHECK(e.clear.ml == 3);
  CHECK(e.clear.mota == 0.0);
  CHECK(e.identity.idfn == 14);
  CHECK(e.identity.idf1 == 0.0);
  CHECK(e.hota.hota == 0.0);
  CHECK(e.hota.deta == 0.0);
  CHECK(e.hota.loca == Approx(1.0));

  // No ground truth: every tracker box is an FP; MOTA = −FP / max(1, GT) = −3.
  MotSequence g;
  g.frames = 3;
  g.tracks = {box(1, 1, 0), box(2, 1, 0), box(3, 1, 0)};
  const MotMetrics n = evaluate_mot(g);
  CHECK(n.clear.fp == 3);
  CHECK(n.clear.mota == Approx(-3.0));
  CHECK(n.identity.idfp == 3);
  CHECK(n.hota.hota == 0.0);

  // Nothing at all.
  const MotMetrics z = evaluate_mot(MotSequence{});
  CHECK(z.clear.mota == 0.0);
  CHECK(z.hota.hota == 0.0);
}

TEST_CASE("MOT metrics over sequences: summed counts, AssA weighted by TP", "[track][mot]") {
  const std::vector<MotSequence> seqs = {switch_and_false_positive(), iou_one_then_06()};
  const MotMetrics m = evaluate_mot(seqs);
  // CLEAR: TP 8 + 2, FP 1 + 0, IDSW 1 + 0: MOTA = (10 − 1 − 1) / 10 = 0.8;
  // MOTP = (8 + 1.6) / 10.
  CHECK(m.clear.tp == 10);
  CHECK(m.clear.mota == Approx(0.8));
  CHECK(m.clear.motp == Approx(0.96));
  // Identity: IDTP 6 + 2, IDFP 3 + 0, IDFN 2 + 0: IDF1 = 8 / (8 + 1.5 + 1).
  CHECK(m.identity.idf1 == Approx(8.0 / 10.5));
  // HOTA, α ≤ 0.60: TP 10, FN 0, FP 1: DetA = 10/11; AssA = (0.75·8 + 1·2) / 10 = 0.8.
  //       α ≥ 0.65: TP 9, FN 1, FP 2: DetA = 9/12; AssA = (0.75·8 + 1/3·1) / 9 = 19/27.
  check_split_at_06(m.hota.deta_alpha, 10.0 / 11.0, 0.75);
  check_split_at_06(m.hota.assa_alpha, 0.8, 19.0 / 27.0);
  CHECK(m.hota.hota == Approx((12 * std::sqrt(8.0 / 11.0) + 7 * std::sqrt(19.0 / 36.0)) / 19));

  // One sequence combined is that sequence.
  const MotMetrics one = evaluate_mot(std::vector<MotSequence>{iou_one_then_06()});
  CHECK(one.hota.hota == Approx(43.0 / 57.0));
}

TEST_CASE("MOT metrics: a repeated id in a frame and a box past the last frame are errors", "[track][mot]") {
  MotSequence s;
  s.frames = 2;
  s.gt = {box(1, 1, 0), box(1, 1, 100)};
  CHECK_THROWS_WITH(evaluate_mot(s), Catch::Contains("frame 1") && Catch::Contains("id 1 more than once"));
  s.gt = {box(3, 1, 0)};
  CHECK_THROWS_AS(evaluate_mot(s), omnidist::Error);
  s.gt = {box(1, 1, 0)};
  s.tracks = {box(2, 4, 0), box(2, 4, 50)};
  CHECK_THROWS_WITH(evaluate_mot(s), Catch::Contains("tracker id 4"));
}
