#include <catch2/catch.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <filesystem>
#include <fstream>

#include "data/data_test_util.hpp"
#include "omnidist/data/convert.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/dataset_check.hpp"
#include "omnidist/data/synth.hpp"
#include "omnidist/geometry/calibration.hpp"

using namespace omnidist::data;
using omnidist::data::test::mask_box;
using omnidist::data::test::TempDir;
namespace fs = std::filesystem;

namespace {

// 128x128 "fisheye" images with filled discs; an equidistant calibration.
std::string make_fisheye(const TempDir& tmp, int n) {
  DatasetConfig c;
  c.names = {"person", "car"};
  c.d_max = 30;
  c.calibration = "calibration.yaml";
  omnidist::geometry::Calibration cal;
  cal.lens = omnidist::geometry::Lens::equidistant(128 / 3.14159265358979);  // 180° over 128 px
  cal.cx = cal.cy = 64;
  cal.width = cal.height = 128;
  cal.camera_height = 3;
  omnidist::geometry::write_calibration(tmp / "calibration.yaml", cal);
  DatasetWriter w(tmp.str(), c);
  for (int i = 0; i < n; ++i) {
    Sample s;
    s.stem = "f" + std::to_string(i);
    s.image = cv::Mat::zeros(128, 128, CV_8UC3);
    cv::Point centre(30 + 10 * i, 40 + 5 * i);
    cv::circle(s.image, centre, 6, cv::Scalar(255, 255, 255), cv::FILLED);
    Object o;
    o.cls = i % 2;
    cv::Mat gray;
    cv::cvtColor(s.image, gray, cv::COLOR_BGR2GRAY);
    o.box = mask_box(gray);
    o.distance = 5.f + i;
    s.objects = {o};
    s.camera_height = 3;
    w.add(i < n - 1 ? "train" : "val", s, ".png");
  }
  w.finish();
  return tmp.str();
}

}  // namespace

TEST_CASE("dataset check: counts, histograms and every problem", "[data][check]") {
  TempDir tmp("check");
  auto root = make_fisheye(tmp, 5);
  {
    auto r = check_dataset(root, 2);
    CHECK(r.ok());
    REQUIRE(r.splits.size() == 2);
    CHECK(r.splits[0].split == "train");
    CHECK(r.splits[0].images == 4);
    CHECK(r.splits[0].usable == 4);
    CHECK(r.splits[0].classes == std::vector<size_t>{2, 2});
    CHECK(r.splits[0].distance_bins[1] == 1);  // bins of 3 m: 5 m in 3..6
    CHECK(r.splits[0].distance_bins[2] == 3);  // 6, 7, 8 m in 6..9
    CHECK(r.splits[0].with_meta == 4);
    auto text = format_check_report(r);
    CHECK(text.find("[train] 4 images, 4 usable") != std::string::npos);
    CHECK(text.find("0 problem(s)") != std::string::npos);
  }
  // Break things.
  std::ofstream(tmp / "images/train/f1.png") << "corrupt";
  fs::remove(tmp / "images/train/f2.png");
  std::ofstream(tmp / "labels/train/f3.txt") << "0 0.5 0.5 0.1 0.1 4\n0 0.5 0.5 0.1\n"
                                                "5 0.5 0.5 0.1 0.1 4\n0 1.2 0.5 0.1 0.1 -1\n"
                                                "0 0.5 0.5 0.1 0.1 -0.5\n";
  auto r = check_dataset(root, 1);
  CHECK_FALSE(r.ok());
  CHECK(r.splits[0].images == 3);
  CHECK(r.splits[0].usable == 1);
  std::vector<std::string> where;
  for (auto& i : r.issues) where.push_back(fs::path(i.file).filename().string() + ":" + std::to_string(i.line));
  // Sorted by path (images/ before labels/), then line.
  CHECK(where == std::vector<std::string>{"f1.png:0", "f2.txt:0", "f3.txt:2", "f3.txt:3",
                                          "f3.txt:4", "f3.txt:5"});
  auto text = format_check_report(r, 2);
  CHECK(text.find("6 problem(s):") != std::string::npos);
  CHECK(text.find("... 4 more") != std::string::npos);
}

TEST_CASE("convert to equirect: images and boxes through the geometry maps", "[data][convert]") {
  TempDir tmp("convert");
  auto src = make_fisheye(tmp, 4);
  auto dst = tmp / "eq";
  EquirectConvertOptions o;
  o.width = 256;
  o.height = 64;
  auto cfg = convert_to_equirect(src, dst, o);
  CHECK(cfg.equirect());
  CHECK(fs::exists(fs::path(dst) / "calibration_fisheye.yaml"));
  auto back = read_dataset_config(dst);
  CHECK(back.projection == "equirect");
  CHECK(back.names == cfg.names);
  auto ds = Dataset::open(dst, "train");
  REQUIRE(ds.size() == 3);
  for (size_t i = 0; i < ds.size(); ++i) {
    auto s = ds.load(i);
    REQUIRE(s);
    CHECK(s->image.size() == cv::Size(256, 64));
    REQUIRE(s->objects.size() == 1);
    CHECK(s->objects[0].distance == 5.f + float(i));
    CHECK(s->camera_height == 3);
    cv::Mat gray;
    cv::cvtColor(s->image, gray, cv::COLOR_BGR2GRAY);
    auto m = mask_box(gray);
    const auto& b = s->objects[0].box;
    INFO("box " << b << " mask " << m);
    // The equirect box is that of the fisheye *box's* region, so it contains
    // the disc's equirect mask and is somewhat larger (the box corners).
    CHECK(b.x <= m.x + 1.5f);
    CHECK(b.y <= m.y + 1.5f);
    CHECK(b.x + b.width >= m.x + m.width - 1.5f);
    CHECK(b.y + b.height >= m.y + m.height - 1.5f);
    CHECK(b.width <= 1.6f * m.width + 4);
    CHECK(b.height <= 1.6f * m.height + 4);
  }
  CHECK(check_dataset(dst).ok());
}

TEST_CASE("dataset check: a generated count that disagrees, and images without a label file", "[data][check]") {
  TempDir tmp("check-count");
  omnidist::data::SynthOptions o;
  o.preset = "ulm";
  o.n = 10;
  o.imgsz = 64;
  o.supersample = 1;
  o.out = tmp.str();
  o.progress = false;
  omnidist::data::generate_synth_dataset(o);
  CHECK(check_dataset(tmp.str(), 1).ok());
  // An image more than dataset.yaml's info.n, without a label file.
  cv::imwrite(tmp / "images/train/extra.png", cv::Mat(64, 64, CV_8UC3, cv::Scalar(90, 90, 90)));
  const auto r = check_dataset(tmp.str(), 1);
  CHECK_FALSE(r.ok());
  bool named = false;
  for (const auto& i : r.issues) named = named || i.message.find("info.n says 10 generated images, but the splits hold 11") != std::string::npos;
  CHECK(named);
  CHECK(r.splits[0].without_label_file == 1);
  CHECK(format_check_report(r).find("1 without a label file") != std::string::npos);
}
