// MOTChallenge text files: reading the published layouts, round trips with
// OmniDist's distance and range-rate columns, and errors that name file:line.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/track/mot_io.hpp"
#include "test_support.hpp"

using namespace omnidist::track;

namespace {

MotBox make(int frame, int id, float x, float y, float w, float h, float score, int cls, float distance,
            float range_rate) {
  MotBox b;
  b.frame = frame;
  b.id = id;
  b.x = x;
  b.y = y;
  b.w = w;
  b.h = h;
  b.score = score;
  b.cls = cls;
  b.distance = distance;
  b.range_rate = range_rate;
  return b;
}

void check_same(const MotBox& a, const MotBox& b) {
  CHECK(a.frame == b.frame);
  CHECK(a.id == b.id);
  CHECK(a.x == b.x);
  CHECK(a.y == b.y);
  CHECK(a.w == b.w);
  CHECK(a.h == b.h);
  CHECK(a.score == b.score);
  CHECK(a.cls == b.cls);
  CHECK(a.distance == b.distance);
  CHECK(std::isnan(a.range_rate) == std::isnan(b.range_rate));
  if (!std::isnan(a.range_rate)) CHECK(a.range_rate == b.range_rate);
}

/// The InputError of reading `text` as a file, or a failed check.
omnidist::InputError read_error(const std::filesystem::path& p, const std::string& text, bool ground_truth) {
  omnidist::test::write_text(p, text);
  try {
    read_mot_file(p.string(), ground_truth);
  } catch (const omnidist::InputError& e) {
    return e;
  }
  FAIL("no error reading " << p);
  throw;
}

}  // namespace

TEST_CASE("read_mot_file: MOT17 ground truth and tracker results", "[track][mot_io]") {
  const auto dir = omnidist::test::temp_dir("mot_io_read");
  omnidist::test::write_text(dir / "gt.txt",
                             "1,1,912,484,97,109,0,7,1\n"        // not considered: skipped
                             "1,2,1338,418,167,379,1,1,0.86\n"
                             "\n"
                             "2,2,1340.5,419,167,379,1,1,0.9,12.5\n"  // with a distance
                             "3,2,1342,420,167,379,1,1,0.9,13.25,-0.75\r\n");
  const auto gt = read_mot_file((dir / "gt.txt").string(), true);
  REQUIRE(gt.size() == 3);
  check_same(gt[0], make(1, 2, 1338, 418, 167, 379, 1, 1, -1, NAN));
  check_same(gt[1], make(2, 2, 1340.5f, 419, 167, 379, 1, 1, 12.5f, NAN));
  check_same(gt[2], make(3, 2, 1342, 420, 167, 379, 1, 1, 13.25f, -0.75f));

  omnidist::test::write_text(dir / "res.txt",
                             "1,3,794.27,247.59,71.245,174.88,-1,-1,-1,-1\n"
                             "1,4,1648.1,119.61,66.504,163.24,0.98,-1,-1,-1,21.5\n"
                             " 2 , 4 , 1650 , 120 , 66 , 163 , 0.97 , -1 , -1 , -1 , 21 , -0.5 \n");
  const auto res = read_mot_file((dir / "res.txt").string(), false);
  REQUIRE(res.size() == 3);
  check_same(res[0], make(1, 3, 794.27f, 247.59f, 71.245f, 174.88f, -1, 0, -1, NAN));
  check_same(res[1], make(1, 4, 1648.1f, 119.61f, 66.504f, 163.24f, 0.98f, 0, 21.5f, NAN));
  check_same(res[2], make(2, 4, 1650, 120, 66, 163, 0.97f, 0, 21, -0.5f));
}

TEST_CASE("write_mot_file then read_mot_file gives the same boxes", "[track][mot_io]") {
  const auto dir = omnidist::test::temp_dir("mot_io_round_trip");
  const std::vector<MotBox> boxes = {make(1, 0, 0.1f, -3.3f, 10.25f, 20, 0.9f, 2, 7.123f, NAN),
                                     make(1, 5, 1e-3f, 1e4f, 1.0f / 3, 2.0f / 3, 0.123456f, 0, -1, 0.5f),
                                     make(7, 12, 640, 480, 0, 0, 1, 1, 35.5f, -1.25f)};
  for (bool ground_truth : {true, false}) {
    const std::string path = (dir / (ground_truth ? "gt.txt" : "res.txt")).string();
    write_mot_file(path, boxes, ground_truth);
    const auto back = read_mot_file(path, ground_truth);
    REQUIRE(back.size() == boxes.size());
    for (size_t i = 0; i < boxes.size(); ++i) {
      MotBox want = boxes[i];
      if (ground_truth) want.score = 1;  // gt files have a consider flag, not a score
      else want.cls = 0;                 // tracker files have no class
      check_same(back[i], want);
    }
  }
  // The published column order, the distance in column 10 (gt) or 11 (tracker).
  write_mot_file((dir / "one.txt").string(), {boxes[2]}, false);
  CHECK(omnidist::read_file((dir / "one.txt").string()) == "7,12,640,480,0,0,1,-1,-1,-1,35.5,-1.25\n");
  write_mot_file((dir / "one.txt").string(), {boxes[2]}, true);
  CHECK(omnidist::read_file((dir / "one.txt").string()) == "7,12,640,480,0,0,1,1,1,35.5,-1.25\n");
  CHECK_THROWS(write_mot_file((dir / "bad.txt").string(), {make(0, 1, 0, 0, 1, 1, 1, 0, -1, NAN)}, false));
}

TEST_CASE("read_mot_file: bad lines are errors naming file and line", "[track][mot_io]") {
  const auto dir = omnidist::test::temp_dir("mot_io_errors");
  const auto p = dir / "gt.txt";
  const std::string ok = "1,1,0,0,10,10,1,1,1\n";
  struct Case {
    std::string line;
    bool ground_truth;
    std::string says;
  };
  const std::vector<Case> cases = {
      {"2,1,0,zero,10,10,1,1,1", true, "column 4 'zero' is not a number"},
      {"2,1,0,0,10", true, "5 columns"},
      {"2,-1,0,0,10,10,1,1,1", true, "id -1"},
      {"2,-1,0,0,10,10,0.9,-1,-1,-1", false, "id -1"},
      {"0,1,0,0,10,10,1,1,1", true, "frame 0"},
      {"1.5,1,0,0,10,10,1,1,1", true, "frame 1.5 is not an integer"},
      {"2,1,0,0,-10,10,1,1,1", true, "negative box width"},
      {"2,1,0,nan,10,10,1,1,1", false, "not finite"},
      {"2,1,0,0,10,10,1,,1", true, "column 8"},
  };
  for (const Case& c : cases) {
    INFO(c.line);
    const omnidist::InputError e = read_error(p, ok + "\n" + c.line + "\n", c.ground_truth);
    CHECK(e.file() == p.string());
    CHECK(e.line() == 3);
    CHECK_THAT(e.what(), Catch::StartsWith(p.string() + ":3: ") && Catch::Contains(c.says));
  }
  CHECK_THROWS_AS(read_mot_file((dir / "missing.txt").string(), true), omnidist::InputError);
}

TEST_CASE("read_mot_detections: values a detection cannot have are errors naming file and line", "[track][mot_io][inputs]") {
  const auto dir = omnidist::test::temp_dir("mot_io_det_errors");
  const auto p = dir / "det.txt";
  const std::string ok = "1,-1,0,0,10,10,0.9,-1,-1,-1,5.5\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"2000000000,-1,0,0,10,10,0.9,-1,-1,-1,5", "frame 2000000000"},
      {"2,-1,0,0,10,10,nan,-1,-1,-1,5", "score (column 7) is not finite"},
      {"2,-1,0,0,10,10,7.5,-1,-1,-1,5", "score 7.5"},
      {"2,-1,0,0,10,10,-0.2,-1,-1,-1,5", "score -0.2"},
      {"2,-1,0,0,10,10,0.9,-1,-1,-1,nan", "distance nan (column 11)"},
      {"2,-1,0,0,10,10,0.9,-1,-1,-1,-3", "distance -3"},
      {"2,-1,0,0,1e30,10,0.9,-1,-1,-1,5", "beyond"},
      {"2,-1,1e30,0,10,10,0.9,-1,-1,-1,5", "beyond"},
      {"2,-1,0,0,10,10,0.9,-1,-1,-1,5,inf", "range rate (column 12)"},
  };
  for (const auto& [line, says] : cases) {
    INFO(line);
    omnidist::test::write_text(p, ok + line + "\n");
    try {
      read_mot_detections(p.string());
      FAIL("no error");
    } catch (const omnidist::InputError& e) {
      CHECK(e.line() == 2);
      CHECK_THAT(e.what(), Catch::StartsWith(p.string() + ":2: ") && Catch::Contains(says));
    }
  }
  // -1: the distance is unknown (the documented convention), not an error.
  omnidist::test::write_text(p, ok + "2,-1,0,0,10,10,0.9,-1,-1,-1,-1\n");
  CHECK(read_mot_detections(p.string()).at(1).distance == -1);
  // Ground truth: the same id twice in a frame names both lines.
  const auto g = dir / "gt.txt";
  const omnidist::InputError e = read_error(g, "1,4,0,0,10,10,1,1,1\n2,4,0,0,10,10,1,1,1\n2,4,9,0,10,10,1,1,1\n", true);
  CHECK(e.line() == 3);
  CHECK_THAT(e.what(), Catch::Contains("id 4 appears twice in frame 2 (also on line 2)"));
}

TEST_CASE("seqinfo.ini: frame rate and length are checked, naming file and line", "[track][mot_io][inputs]") {
  const auto dir = omnidist::test::temp_dir("mot_io_seqinfo");
  const auto ini = (dir / "seqinfo.ini").string();
  CHECK(seqinfo_frame_rate(ini) == 0);  // no file
  omnidist::test::write_text(ini, "[Sequence]\nname=x\nframeRate = 12.5\nseqLength=300\n");
  CHECK(seqinfo_frame_rate(ini) == 12.5);
  CHECK(seqinfo_length(ini) == 300);
  for (const std::string bad : {"nan", "-5", "0", "1e-100", "inf", "fast"}) {
    omnidist::test::write_text(ini, "[Sequence]\nframeRate=" + bad + "\nseqLength=3.5\n");
    CHECK_THROWS_WITH(seqinfo_frame_rate(ini), Catch::StartsWith(ini + ":2: ") && Catch::Contains("frameRate"));
    CHECK_THROWS_WITH(seqinfo_length(ini), Catch::StartsWith(ini + ":3: ") && Catch::Contains("seqLength"));
  }
  for (double bad : {1e-100, -5.0, 0.0, double(NAN), 1e9})
    CHECK_THROWS_WITH(check_frame_rate(bad, "--fps"), Catch::Contains("--fps"));
  CHECK_NOTHROW(check_frame_rate(29.97, "--fps"));
}
