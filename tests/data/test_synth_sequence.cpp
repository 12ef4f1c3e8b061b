// Synthetic sequences: the MOTChallenge layout, ids that follow their objects,
// distances and range rates against the motion (bounds and finite
// differences), the boat camera's motion seen through the geometry API,
// staged encounters, determinism and option errors.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <opencv2/imgcodecs.hpp>

#include "data_test_util.hpp"
#include "omnidist/core/atomic_file.hpp"
#include "omnidist/data/synth_sequence.hpp"
#include "omnidist/geometry/calibration.hpp"

using namespace omnidist;
using namespace omnidist::data;
namespace fs = std::filesystem;

namespace {
SynthSequenceOptions small_seq(const std::string& preset, int frames = 8, double fps = 10, int imgsz = 64) {
  SynthSequenceOptions o;
  o.preset = preset;
  o.frames = frames;
  o.fps = fps;
  o.imgsz = imgsz;
  o.seed = 3;
  o.progress = false;
  return o;
}

struct GtRow {
  int frame = 0, id = 0, flag = 0, cls = 0;
  double x = 0, y = 0, w = 0, h = 0, vis = 0, dist = 0, rate = 0;
};

std::vector<std::vector<double>> read_csv(const std::string& path) {
  std::vector<std::vector<double>> rows;
  std::istringstream in(read_file(path));
  for (std::string line; std::getline(in, line);) {
    std::vector<double> v;
    std::istringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) v.push_back(std::stod(cell));
    rows.push_back(v);
  }
  return rows;
}

std::vector<GtRow> read_gt(const std::string& path) {
  std::vector<GtRow> out;
  for (const auto& v : read_csv(path)) {
    REQUIRE(v.size() == 11);
    out.push_back({int(v[0]), int(v[1]), int(v[6]), int(v[7]), v[2], v[3], v[4], v[5], v[8], v[9], v[10]});
  }
  return out;
}

// (frame, id) → row
std::map<std::pair<int, int>, GtRow> by_frame_id(const std::vector<GtRow>& rows) {
  std::map<std::pair<int, int>, GtRow> m;
  for (const auto& r : rows) CHECK(m.emplace(std::make_pair(r.frame, r.id), r).second);  // one box per id and frame
  return m;
}

double iou(const GtRow& a, const GtRow& b) {
  const double iw = std::min(a.x + a.w, b.x + b.w) - std::max(a.x, b.x);
  const double ih = std::min(a.y + a.h, b.y + b.h) - std::max(a.y, b.y);
  if (iw <= 0 || ih <= 0) return 0;
  return iw * ih / (a.w * a.h + b.w * b.h - iw * ih);
}
}  // namespace

TEST_CASE("synth sequence: MOTChallenge layout", "[data][synth][sequence]") {
  test::TempDir d("seq-layout");
  const std::string out = d / "seq-ulm";
  const SynthSequenceOptions o = small_seq("ulm");
  const SynthSequenceSummary sum = write_synth_sequence(o, out);
  CHECK(sum.frames == 8);
  CHECK(read_file(out + "/seqinfo.ini") ==
        "[Sequence]\nname=seq-ulm\nimDir=img1\nframeRate=10\nseqLength=8\nimWidth=64\nimHeight=64\nimExt=.jpg\n");
  for (int f = 1; f <= 8; ++f) {
    const cv::Mat im = cv::imread(out + "/img1/00000" + std::to_string(f) + ".jpg");
    REQUIRE(!im.empty());
    CHECK(im.size() == cv::Size(64, 64));
  }
  CHECK(!fs::exists(out + "/img1/000009.jpg"));
  CHECK(geometry::read_calibration(out + "/calibration.yaml").camera_height == 3.0);
  CHECK(read_csv(out + "/gt/camera.txt").size() == 8);

  const auto rows = read_gt(out + "/gt/gt.txt");
  REQUIRE(rows.size() == size_t(sum.rows));
  REQUIRE(!rows.empty());
  std::set<int> ids;
  int last_frame = 0;
  for (const auto& r : rows) {
    CHECK(r.frame >= 1);
    CHECK(r.frame <= 8);
    CHECK(r.frame >= last_frame);  // by frame
    last_frame = r.frame;
    CHECK(r.flag == 1);
    CHECK((r.cls == 1 || r.cls == 2));  // person, car
    CHECK(r.vis >= 0);
    CHECK(r.vis <= 1);
    CHECK(r.x >= 0);
    CHECK(r.y >= 0);
    CHECK(r.w > 0);
    CHECK(r.h > 0);
    CHECK(r.x + r.w <= 64);
    CHECK(r.y + r.h <= 64);
    CHECK(r.dist >= 0);
    CHECK(r.dist <= 12);
    ids.insert(r.id);
  }
  by_frame_id(rows);
  // Ids count from 1 without gaps, one per labelled object.
  REQUIRE(ids.size() == sum.track_objects.size());
  CHECK(*ids.begin() == 1);
  CHECK(*ids.rbegin() == int(ids.size()));
}

TEST_CASE("synth sequence: ids follow their objects and distance and range rate follow the motion",
          "[data][synth][sequence]") {
  for (std::string preset : {"ulm", "loaf"}) {
    INFO(preset);
    test::TempDir d("seq-motion");
    const SynthSequenceOptions o = small_seq(preset, 20, 10, 96);
    const SynthSequenceSummary sum = write_synth_sequence(o, d.str());
    const SynthSequence seq(o);
    const auto rows = read_gt(d / "gt/gt.txt");
    const auto at = by_frame_id(rows);
    const double dt = 1 / o.fps;
    int steps = 0, rates = 0;
    for (const auto& r : rows) {
      REQUIRE(r.id <= int(sum.track_objects.size()));
      const int object = sum.track_objects[size_t(r.id - 1)];
      const double t = seq.frame_time(r.frame - 1);
      const SynthObjectState s = seq.states(t)[size_t(object)];
      // The row is its object's state at the frame's time.
      CHECK(r.cls == s.cls + 1);
      CHECK(r.dist == Approx(s.distance).margin(6e-5));
      CHECK(r.rate == Approx(s.range_rate).margin(6e-5));
      // The range rate is d distance / dt: a central difference on the motion.
      const double eps = 1e-5;
      if (s.distance > 0.5) {
        const double fd = (seq.states(t + eps)[size_t(object)].distance - seq.states(t - eps)[size_t(object)].distance) /
                          (2 * eps);
        CHECK(s.range_rate == Approx(fd).margin(1e-3));
      }
      // The next frame's row of the same id: the distance moves by at most speed·dt
      // (it is 1-Lipschitz in the footprint's position), and the forward difference
      // of the file's distances matches its range rate within the curvature bound
      // |d''| <= v²/d + v·ω_max (ω_max = 1 rad/s), times dt/2, plus the 4-decimal rounding.
      auto next = at.find({r.frame + 1, r.id});
      if (next == at.end()) continue;
      const double step = next->second.dist - r.dist, v = s.speed;
      CHECK(std::abs(step) <= v * dt + 1e-4);
      ++steps;
      const double d_lo = std::min(r.dist, next->second.dist) - v * dt;
      if (d_lo < 0.5) continue;
      const double bound = (v * v / d_lo + v * 1.0) * dt / 2 + 2e-4 / dt;
      CHECK(std::abs(step / dt - r.rate) <= bound);
      ++rates;
    }
    CHECK(steps > 10);
    CHECK(rates > 10);
  }
}

TEST_CASE("synth sequence: tracks are born and die at the edge of the view", "[data][synth][sequence]") {
  for (std::string preset : {"ulm", "loaf", "boat"}) {
    INFO(preset);
    SynthSequenceOptions o = small_seq(preset, 600, 10);
    const SynthSequence seq(o);
    int births = 0, deaths = 0;
    std::vector<SynthObjectState> prev = seq.states(0);
    for (int f = 1; f < o.frames; ++f) {
      const std::vector<SynthObjectState> now = seq.states(seq.frame_time(f));
      for (size_t k = 0; k < now.size(); ++k) {
        births += !prev[k].in_view && now[k].in_view;
        deaths += prev[k].in_view && !now[k].in_view;
        CHECK(now[k].in_view == (now[k].distance <= seq.preset().d_max));
      }
      prev = now;
    }
    CHECK(births > 0);
    CHECK(deaths > 0);
  }
}

TEST_CASE("synth sequence: staged encounters cross boxes and occlude", "[data][synth][sequence]") {
  for (std::string preset : {"ulm", "loaf", "boat"}) {
    INFO(preset);
    test::TempDir d("seq-cross");
    const SynthSequenceOptions o = small_seq(preset, 10, 5, preset == "boat" ? 256 : 128);
    write_synth_sequence(o, d.str());
    const auto rows = read_gt(d / "gt/gt.txt");
    bool crossed = false, occluded = false;
    for (size_t i = 0; i < rows.size(); ++i) {
      occluded |= rows[i].vis < 0.9;
      for (size_t j = i + 1; j < rows.size() && rows[j].frame == rows[i].frame; ++j) crossed |= iou(rows[i], rows[j]) > 0.1;
    }
    CHECK(crossed);
    CHECK(occluded);
  }
}

TEST_CASE("synth sequence: the boat camera's motion moves a static object's box, not its distance",
          "[data][synth][sequence]") {
  test::TempDir d("seq-boat");
  const SynthSequenceOptions o = small_seq("boat", 16, 5, 256);
  const SynthSequenceSummary sum = write_synth_sequence(o, d.str());
  const SynthSequence seq(o);
  // The camera rolls and pitches (a few degrees) and heaves; camera.txt says so.
  const auto cam = read_csv(d / "gt/camera.txt");
  REQUIRE(cam.size() == 16);
  double pitch_lo = 1e9, pitch_hi = -1e9, roll_lo = 1e9, roll_hi = -1e9;
  for (size_t f = 0; f < cam.size(); ++f) {
    const geometry::Pose p = seq.camera_pose(seq.frame_time(int(f)));
    CHECK(cam[f][1] == Approx(p.height).margin(1e-4));
    CHECK(cam[f][2] == Approx(p.pitch * 180 / 3.14159265358979).margin(1e-4));
    CHECK(cam[f][3] == Approx(p.roll * 180 / 3.14159265358979).margin(1e-4));
    CHECK(std::abs(cam[f][2]) < 4.01);
    CHECK(std::abs(cam[f][3]) < 6.01);
    pitch_lo = std::min(pitch_lo, cam[f][2]), pitch_hi = std::max(pitch_hi, cam[f][2]);
    roll_lo = std::min(roll_lo, cam[f][3]), roll_hi = std::max(roll_hi, cam[f][3]);
  }
  CHECK(std::max(pitch_hi - pitch_lo, roll_hi - roll_lo) > 1.0);

  std::map<int, std::vector<GtRow>> tracks;
  for (const auto& r : read_gt(d / "gt/gt.txt")) tracks[r.id].push_back(r);
  int static_tracks = 0, projected = 0;
  double moved = 0;
  for (const auto& [id, rows] : tracks) {
    const int object = sum.track_objects[size_t(id - 1)];
    if (seq.states(0)[size_t(object)].speed != 0 || rows.size() < 8) continue;
    ++static_tracks;
    double cx_lo = 1e9, cx_hi = -1e9, cy_lo = 1e9, cy_hi = -1e9;
    for (const auto& r : rows) {
      INFO("id " << id << " frame " << r.frame << " box " << r.x << "," << r.y << " " << r.w << "x" << r.h);
      CHECK(r.dist == rows[0].dist);  // the true ground distance stays
      CHECK(r.rate == 0);
      cx_lo = std::min(cx_lo, r.x + r.w / 2), cx_hi = std::max(cx_hi, r.x + r.w / 2);
      cy_lo = std::min(cy_lo, r.y + r.h / 2), cy_hi = std::max(cy_hi, r.y + r.h / 2);
      // The contact point, projected through the frame's camera (geometry API),
      // lies on the box (up to the half-pixel sampling) when the box is large
      // enough for the samples to resolve its corners.
      if (r.w < 3 || r.h < 3) continue;
      const double t = seq.frame_time(r.frame - 1);
      const Eigen::Vector2d c = seq.states(t)[size_t(object)].contact;
      const geometry::Camera camera = seq.scene(t).camera;
      const auto px = camera.world_to_pixel(Eigen::Vector3d(c.x(), c.y(), camera.pose().height));
      REQUIRE(px);
      INFO("contact at pixel " << px->x() << "," << px->y());
      CHECK(px->x() >= r.x - 1);
      CHECK(px->x() <= r.x + r.w + 1);
      CHECK(px->y() >= r.y - 1);
      CHECK(px->y() <= r.y + r.h + 1);
      ++projected;
    }
    moved = std::max(moved, std::max(cx_hi - cx_lo, cy_hi - cy_lo));
  }
  CHECK(moved > 1.0);  // boxes of static objects move (those near the roll and pitch axes less)
  CHECK(static_tracks > 0);
  CHECK(projected > 0);
}

TEST_CASE("synth sequence: the same seed gives the same files whatever the thread count",
          "[data][synth][sequence]") {
  test::TempDir a("seq-a"), b("seq-b"), c("seq-c");
  SynthSequenceOptions o = small_seq("boat", 6);
  o.workers = 1;
  write_synth_sequence(o, a.str());
  o.workers = 2;
  write_synth_sequence(o, b.str());
  for (const char* f : {"gt/gt.txt", "gt/camera.txt", "img1/000001.jpg", "img1/000006.jpg", "calibration.yaml"})
    CHECK(read_file(a / f) == read_file(b / f));
  o.seed = 4;
  write_synth_sequence(o, c.str());
  CHECK(read_file(c / "gt/gt.txt") != read_file(a / "gt/gt.txt"));
}

TEST_CASE("synth sequence: bad options are errors naming the flag", "[data][synth][sequence]") {
  test::TempDir d("seq-bad");
  auto fails = [&](SynthSequenceOptions o, const std::string& flag) {
    INFO(flag);
    CHECK_THROWS_WITH(write_synth_sequence(o, d.str()), Catch::Contains(flag));
  };
  SynthSequenceOptions o = small_seq("ulm");
  auto with = [&](auto change) {
    SynthSequenceOptions c = o;
    change(c);
    return c;
  };
  fails(with([](auto& c) { c.preset = "lake"; }), "--preset");
  fails(with([](auto& c) { c.frames = 0; }), "--frames");
  fails(with([](auto& c) { c.fps = 0; }), "--fps");
  fails(with([](auto& c) { c.fps = std::nan(""); }), "--fps");
  fails(with([](auto& c) { c.frames = 100000, c.fps = 10; }), "--frames");
  fails(with([](auto& c) { c.imgsz = 16; }), "--imgsz");
  fails(with([](auto& c) { c.supersample = 9; }), "--supersample");
  fails(with([](auto& c) { c.ext = "bmp"; }), "--format");
  CHECK_THROWS_WITH(write_synth_sequence(o, ""), Catch::Contains("--out"));
  CHECK(fs::is_empty(d.path));  // nothing was written

  // A non-empty folder is refused unless overwrite, which replaces the sequence.
  write_synth_sequence(o, d.str());
  std::ofstream(d / "notes.txt") << "mine\n";
  o.frames = 3;
  CHECK_THROWS_WITH(write_synth_sequence(o, d.str()), Catch::Contains("--out is not empty") && Catch::Contains("--overwrite"));
  o.overwrite = true;
  write_synth_sequence(o, d.str());
  CHECK(std::distance(fs::directory_iterator(d / "img1"), fs::directory_iterator{}) == 3);
  CHECK(fs::exists(d / "notes.txt"));
}
