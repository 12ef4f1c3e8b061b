// eval-track's distance scores on hand-made sequences: the tracked and the
// per-frame error over the same pairs, eval's bin rule, per class, and the
// range-rate and closest-approach-time errors of an object that passes.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "omnidist/core/error.hpp"
#include "omnidist/track/mot_io.hpp"
#include "omnidist/track/track_eval.hpp"
#include "test_support.hpp"

using namespace omnidist;
using namespace omnidist::track;

namespace {

MotBox box(int frame, int id, float x, float distance, int cls = 1, float rate = NAN) {
  MotBox b;
  b.frame = frame, b.id = id, b.x = x, b.y = 0, b.w = 20, b.h = 20, b.cls = cls;
  b.distance = distance, b.range_rate = rate, b.score = 1;
  return b;
}

}  // namespace

TEST_CASE("eval-track: tracked and per-frame errors over the same pairs, binned by eval's rule", "[track][eval]") {
  // Object 1 at 8 m (the last edge: eval puts it in the last bin), object 2 at 2 m.
  std::vector<MotBox> gt, trk;
  std::map<std::pair<int, int>, float> measured;
  for (int f = 1; f <= 4; ++f) {
    gt.push_back(box(f, 1, 0, 8.0f));
    gt.push_back(box(f, 2, 100, 2.0f, 2));
    trk.push_back(box(f, 7, 0, 8.5f));
    trk.push_back(box(f, 9, 100, 2.2f));
    measured[{f, 7}] = 9.0f;
    if (f != 3) measured[{f, 9}] = 3.0f;  // frame 3: the track coasted, no per-frame distance
  }
  const auto r = evaluate_tracks(gt, trk, measured, {0, 4, 8});
  CHECK(r.matched == 8);
  CHECK(r.unmeasured == 1);
  CHECK(r.tracked.n == 7);
  CHECK(r.per_frame.n == 7);
  CHECK(r.tracked.abs_err() == Approx((4 * 0.5 + 3 * 0.2) / 7));
  CHECK(r.per_frame.abs_err() == Approx((4 * 1.0 + 3 * 1.0) / 7));
  REQUIRE(r.bins.size() == 2);
  CHECK(r.bins[0].tracked.n == 3);
  CHECK(r.bins[1].tracked.n == 4);  // 8 m == the last edge
  CHECK(r.bins[1].tracked.abs_err() == Approx(0.5));
  // Per class of the ground truth.
  REQUIRE(r.classes.size() == 2);
  CHECK(r.classes[0].cls == 1);
  CHECK(r.classes[0].tracked.abs_err() == Approx(0.5));
  CHECK(r.classes[0].bins[1].per_frame.abs_err() == Approx(1.0));
  CHECK(r.classes[1].cls == 2);
  CHECK(r.classes[1].tracked.n == 3);
  CHECK(r.classes[1].bins[0].tracked.abs_err() == Approx(0.2));
  const Json j = r.to_json();
  CHECK(j.at("distance").at("classes").size() == 2);
  CHECK(j.at("distance").at("unmeasured").get<long>() == 1);
  // A tracker without per-frame distances: every pair counts for the tracked error.
  CHECK(evaluate_tracks(gt, trk, {}, {}).tracked.n == 8);
}

TEST_CASE("eval-track: an object passing the camera, its range rate and time to closest approach", "[track][eval]") {
  // At 10 fps: true range |t − 2 s|·5 m/s + 3 m, closest at frame 21 (t = 2 s).
  std::vector<MotBox> gt, trk;
  std::map<std::pair<int, int>, float> cpa;
  for (int f = 1; f <= 41; ++f) {
    const double t = (f - 1) / 10.0;
    const float d = float(3 + 5 * std::abs(t - 2)), rate = t < 2 ? -5.0f : 5.0f;
    gt.push_back(box(f, 1, 0, d, 1, rate));
    trk.push_back(box(f, 4, 0, d, 1, rate + 1.0f));  // range rate 1 m/s off
    cpa[{f, 4}] = float(std::max(0.0, 2 - t) + 0.25);  // 0.25 s late
    gt.push_back(box(f, 2, 200, 20.0f - 0.1f * f, 1, -1.0f));  // approaching only: not passing
    trk.push_back(box(f, 5, 200, 20.0f - 0.1f * f, 1, -1.0f));
  }
  const auto r = evaluate_tracks(gt, trk, {}, {}, 0.5, cpa, 10);
  CHECK(r.passing_objects == 1);
  CHECK(r.passing_rate.n == 41);
  CHECK(r.passing_rate.abs_err() == Approx(1.0));
  CHECK(r.tcpa.n == 20);  // the frames before the closest approach
  CHECK(r.tcpa.abs_err() == Approx(0.25).margin(1e-5));
  CHECK(r.rate_abs_err() == Approx(0.5));  // both objects
}

TEST_CASE("eval-track from files: seqinfo's length and frame rate, --iou, duplicate ids", "[track][eval][inputs]") {
  namespace fs = std::filesystem;
  const auto dir = omnidist::test::temp_dir("track_eval_files");
  fs::create_directories(dir / "seq/gt");
  std::ofstream(dir / "seq/gt/gt.txt") << "1,1,0,0,10,10,1,1,1,5\n2,1,0,0,10,10,1,1,1,5\n";
  std::ofstream(dir / "trk.txt") << "1,3,0,0,10,10,0.9,-1,-1,-1,5\n2,3,0,0,10,10,0.9,-1,-1,-1,5\n";
  const std::string seq = (dir / "seq").string(), trk = (dir / "trk.txt").string();
  CHECK(evaluate_track_files(seq, trk, {}).mot.clear.mota == Approx(1.0));
  for (double bad : {1.5, -1.0, 0.0, double(NAN)})
    CHECK_THROWS_WITH(evaluate_track_files(seq, trk, {}, bad), Catch::Contains("--iou"));
  // A sequence of one frame: the ground truth's line 2 and the tracks' line 2 are past it.
  std::ofstream(dir / "seq/seqinfo.ini") << "[Sequence]\nframeRate=10\nseqLength=1\n";
  CHECK_THROWS_WITH(evaluate_track_files(seq, trk, {}), Catch::Contains("gt.txt:2") && Catch::Contains("seqLength"));
  for (const std::string rate : {"nan", "-5", "1e-100", "ten"}) {
    std::ofstream(dir / "seq/seqinfo.ini") << "[Sequence]\nframeRate=" << rate << "\nseqLength=2\n";
    CHECK_THROWS_WITH(evaluate_track_files(seq, trk, {}), Catch::Contains("seqinfo.ini:2") && Catch::Contains("frameRate"));
  }
  std::ofstream(dir / "seq/seqinfo.ini") << "[Sequence]\nframeRate=10\nseqLength=2\n";
  CHECK(evaluate_track_files(seq, trk, {}).mot.clear.tp == 2);
  std::ofstream(dir / "trk.txt") << "1,3,0,0,10,10,0.9,-1,-1,-1,5\n1,3,50,0,10,10,0.9,-1,-1,-1,5\n";
  CHECK_THROWS_WITH(evaluate_track_files(seq, trk, {}),
                    Catch::Contains("trk.txt:2") && Catch::Contains("id 3 appears twice in frame 1 (also on line 1)"));
}

TEST_CASE("eval-track: the closest approach of an object that stays at its least range is the middle of it",
          "[track][eval]") {
  // A car alongside: the range to its nearest point stays 3 m from frame 4 to frame 8.
  const std::vector<float> d = {6, 5, 4, 3, 3, 3, 3, 3, 4, 5, 6};
  std::vector<MotBox> gt, trk;
  std::map<std::pair<int, int>, float> cpa;
  for (int f = 1; f <= int(d.size()); ++f) {
    gt.push_back(box(f, 1, 0, d[size_t(f - 1)]));
    trk.push_back(box(f, 2, 0, d[size_t(f - 1)]));
    cpa[{f, 2}] = float(std::max(0, 6 - f) / 10.0);  // frame 6 at 10 fps
  }
  const auto r = evaluate_tracks(gt, trk, {}, {}, 0.5, cpa, 10);
  REQUIRE(r.passing_objects == 1);
  CHECK(r.tcpa.n == 5);
  CHECK(r.tcpa.abs_err() == Approx(0).margin(1e-6));
}
