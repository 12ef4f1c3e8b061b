#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include "data/data_test_util.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/data/labels.hpp"

using namespace omnidist::data;
using omnidist::data::test::TempDir;

TEST_CASE("labels: round trip through the file format", "[data][labels]") {
  TempDir tmp("labels");
  const cv::Size size(640, 480);
  std::vector<Object> objs(3);
  objs[0].cls = 0, objs[0].box = {10.5f, 20.25f, 100, 50}, objs[0].distance = 12.5f;
  objs[1].cls = 2, objs[1].box = {0, 0, 640, 480}, objs[1].distance = -1;
  objs[2].cls = 1, objs[2].box = {300, 400, 20, 80}, objs[2].distance = 0;
  objs[2].polygon = {{300, 400}, {320, 400}, {310, 480}};
  write_labels(tmp / "labels/train/a.txt", objs, size);
  write_polygons(tmp / "polygons/train/a.txt", objs, size);

  auto back = read_labels(tmp / "labels/train/a.txt", size);
  REQUIRE(back);
  REQUIRE(back->size() == 3);
  REQUIRE(read_polygons(tmp / "polygons/train/a.txt", size, *back));
  for (size_t i = 0; i < 3; ++i) {
    CHECK((*back)[i].cls == objs[i].cls);
    CHECK((*back)[i].box.x == Approx(objs[i].box.x).margin(1e-3));
    CHECK((*back)[i].box.y == Approx(objs[i].box.y).margin(1e-3));
    CHECK((*back)[i].box.width == Approx(objs[i].box.width).margin(1e-3));
    CHECK((*back)[i].box.height == Approx(objs[i].box.height).margin(1e-3));
    CHECK((*back)[i].distance == objs[i].distance);
    REQUIRE((*back)[i].polygon.size() == objs[i].polygon.size());
  }
  CHECK((*back)[2].polygon[2].x == Approx(310).margin(1e-3));
  CHECK((*back)[2].polygon[2].y == Approx(480).margin(1e-3));
  auto text = format_labels(objs, size);
  CHECK(text.rfind("0 0.09453", 0) == 0);
  CHECK(text.find(" 0.0942708 0.15625 0.104167 12.5\n2 0.5 0.5 1 1 -1\n") != std::string::npos);
}

TEST_CASE("labels: missing file, blank lines, 5 columns", "[data][labels]") {
  TempDir tmp("labels");
  auto none = read_labels(tmp / "nope.txt", {100, 100});
  REQUIRE(none);
  CHECK(none->empty());
  auto r = parse_labels("\n0 0.5 0.5 0.2 0.2\n\n  \n1 0.5 0.5 0.1 0.1 3\n", "x.txt", {100, 100});
  REQUIRE(r);
  REQUIRE(r->size() == 2);
  CHECK((*r)[0].distance == -1);
  CHECK((*r)[1].distance == 3);
  CHECK((*r)[0].box.x == Approx(40));
}

TEST_CASE("labels: malformed lines give warnings with line numbers", "[data][labels]") {
  const std::string text =
      "0 0.5 0.5 0.2 0.2 10\n"   // 1 ok
      "0 0.5 0.5 0.2\n"          // 2 too few
      "x 0.5 0.5 0.2 0.2 3\n"    // 3 not a number
      "0 0.95 0.5 0.2 0.2 3\n"   // 4 outside (x1 = 1.05)
      "0 0.5 0.5 0.2 0.2 -3\n"   // 5 negative distance
      "1.5 0.5 0.5 0.2 0.2 3\n"  // 6 fractional class
      "0 0.5 0.5 0 0.2 3\n"      // 7 zero width
      "0 0.5 0.5 0.2 0.2 -1\n"   // 8 ok (unknown)
      "0 0.5 0.5 0.2 0.2 nan\n"  // 9 not finite
      "0 0.5 0.5 0.2 0.2 3 7\n"  // 10 too many
      "0 0.995 0.5 0.02 0.2 3\n";  // 11 within tolerance: clipped
  Diagnostics diag;
  diag.set_quiet(true);
  auto r = parse_labels(text, "lab.txt", {200, 100}, &diag);
  CHECK_FALSE(r);  // the sample is skipped
  auto issues = diag.issues();
  std::vector<long> lines;
  for (auto& i : issues) {
    CHECK(i.file == "lab.txt");
    lines.push_back(i.line);
  }
  CHECK(lines == std::vector<long>{2, 3, 4, 5, 6, 7, 9, 10});
  CHECK(issues[0].str().rfind("lab.txt:2: ", 0) == 0);
  CHECK(issues[3].message.find("negative distance") != std::string::npos);
  CHECK(issues[2].message.find("outside") != std::string::npos);

  // Without diagnostics the first problem throws, naming the line.
  try {
    parse_labels(text, "lab.txt", {200, 100});
    FAIL("expected InputError");
  } catch (const omnidist::InputError& e) {
    CHECK(e.line() == 2);
    CHECK(std::string(e.what()).rfind("lab.txt:2:", 0) == 0);
  }
  // Each recorded problem says the image is left out.
  for (auto& i : issues) CHECK(i.message.find("(image skipped)") != std::string::npos);
  // Clipping within tolerance.
  auto ok = parse_labels("0 0.995 0.5 0.02 0.2 3\n", "t.txt", {200, 100});
  REQUIRE(ok);
  CHECK((*ok)[0].box.x + (*ok)[0].box.width == Approx(200));
}

TEST_CASE("labels: polygon problems", "[data][labels]") {
  std::vector<Object> objs(1);
  Diagnostics diag;
  diag.set_quiet(true);
  CHECK_FALSE(parse_polygons("0.1 0.1 0.2\n", "p.txt", {10, 10}, objs, &diag));
  CHECK_FALSE(parse_polygons("0.1 0.1 0.2 0.2 0.3 0.1\n0.1 0.1 0.2 0.2 0.3 0.1\n", "p.txt",
                             {10, 10}, objs, &diag));
  CHECK_FALSE(parse_polygons("0.1 0.1 0.2 0.2 1.5 0.1\n", "p.txt", {10, 10}, objs, &diag));
  CHECK(diag.count() == 3);
  CHECK(objs[0].polygon.empty());
  CHECK(parse_polygons("0.1 0.1 0.2 0.2 0.3 0.1\n\n", "p.txt", {10, 10}, objs, &diag));
  CHECK(objs[0].polygon.size() == 3);
  CHECK(polygon_bounds(objs[0].polygon).width == Approx(2));
}

TEST_CASE("diagnostics report issues sorted by file and line, ties in recorded order", "[data]") {
  // Loader workers record in whatever order they finish; the report must not.
  Diagnostics diag;
  diag.set_quiet(true);
  diag.warn("b.txt", 3, "first b3");
  diag.warn("a.txt", 5, "a5");
  diag.warn("b.txt", 1, "b1");
  diag.warn("a.txt", 2, "a2");
  diag.warn("b.txt", 3, "second b3");
  std::vector<std::string> got;
  for (auto& i : diag.issues()) got.push_back(i.str());
  CHECK(got == std::vector<std::string>{"a.txt:2: a2", "a.txt:5: a5", "b.txt:1: b1", "b.txt:3: first b3",
                                        "b.txt:3: second b3"});
  CHECK(diag.count() == 5);
}

TEST_CASE("labels: numbers beyond float32, absurd distances and runaway files are refused, named", "[data][labels]") {
  auto msg = [](const std::string& text) {
    try {
      parse_labels(text, "l.txt", {100, 100});
    } catch (const omnidist::InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  // 1e308 is a number, just not a float32 one.
  CHECK(msg("0 0.5 0.5 0.2 0.2 1e308\n") == "l.txt:1: '1e308' is beyond the range of float32 (|x| < 3.4e38)");
  CHECK(msg("0 0.5 0.5 0.2 0.2 inf\n") == "l.txt:1: not a finite number: 'inf'");
  CHECK(msg("0 0.5 0.5 0.2 0.2 3m\n") == "l.txt:1: not a number: '3m'");
  // 3.4e38 fits float32 but is no distance.
  CHECK(msg("0 0.5 0.5 0.2 0.2 3.4e38\n") == "l.txt:1: distance 3.4e+38 m beyond 100000 m (a unit error?)");
  CHECK(msg("0 0.5 0.5 0.2 0.2 100000\n") == "accepted");
  // A file of more lines than objects an image can hold stops at the limit.
  std::string many;
  for (long i = 0; i < kMaxObjects; ++i) many += "0 0.5 0.5 0.2 0.2 3\n";
  auto ok = parse_labels(many, "m.txt", {100, 100});
  REQUIRE(ok);
  CHECK(long(ok->size()) == kMaxObjects);
  many += "0 0.5 0.5 0.2 0.2 3\n";
  CHECK(msg(many) == "l.txt:" + std::to_string(kMaxObjects + 1) + ": more than " + std::to_string(kMaxObjects) +
                         " lines (objects of one image); the rest is not read");
  Diagnostics diag;
  diag.set_quiet(true);
  for (int i = 0; i < 5; ++i) many += "x\n";
  CHECK_FALSE(parse_labels(many, "m.txt", {100, 100}, &diag));
  CHECK(diag.count() == 1);
}
