#include <catch2/catch.hpp>

#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <fstream>

#include "data/data_test_util.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/data/coco.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/labels.hpp"
#include "omnidist/data/meta.hpp"

using namespace omnidist::data;
using omnidist::data::test::TempDir;
namespace fs = std::filesystem;

namespace {
void write(const std::string& path, const std::string& text) {
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path) << text;
}
}  // namespace

TEST_CASE("dataset.yaml: round trip and key errors", "[data][formats]") {
  TempDir tmp("dsyaml");
  DatasetConfig c;
  c.names = {"person", "car"};
  c.splits = {{"train", "images/train"}, {"val", "images/val"}};
  c.d_max = 36;
  c.projection = "equirect";
  c.calibration = "calibration.yaml";
  c.info = {{"preset", "loaf"}, {"seed", "3"}};
  write_dataset_config(tmp / "dataset.yaml", c);
  auto r = read_dataset_config(tmp.str());
  CHECK(r.names == c.names);
  CHECK(r.splits == c.splits);
  CHECK(r.d_max == 36);
  CHECK(r.equirect());
  CHECK(r.info == c.info);
  CHECK(r.calibration_path() == (tmp.path / "calibration.yaml").lexically_normal().string());
  CHECK(r.split_path("val") == (tmp.path / "images/val").lexically_normal().string());
  // A split the dataset lacks is named with those it has (not as a config key).
  CHECK_THROWS_WITH(r.split_path("test"), Catch::StartsWith("the dataset has no 'test' split (it has train, val; root "));
  CHECK_THROWS_WITH(r.split_path("tarin"), Catch::EndsWith("; did you mean 'train'?"));

  auto bad = [&](const std::string& text, const std::string& key) {
    try {
      parse_dataset_config(text, tmp.str(), "d.yaml");
      FAIL("expected an error for key " << key);
    } catch (const omnidist::ConfigError& e) {
      CHECK(e.key() == key);
      CHECK(std::string(e.what()).find("d.yaml") != std::string::npos);
    }
  };
  bad("names: [a]\ntrain: x\nd_max: 10\nbogus: 1\n", "bogus");
  bad("train: x\nd_max: 10\n", "names");
  bad("names: [a]\ntrain: x\n", "d_max");
  bad("names: [a]\ntrain: x\nd_max: -1\n", "d_max");
  bad("names: [a]\ntrain: x\nd_max: 5\nprojection: cube\n", "projection");
  bad("names: [a, b]\nnc: 3\ntrain: x\nd_max: 5\n", "nc");
  bad("names: [a]\nd_max: 5\n", "train");
  CHECK_THROWS_AS(parse_dataset_config("names: [a\n", ".", "d.yaml"), omnidist::InputError);
  // YOLOv8-style names map and `path`.
  auto y8 = parse_dataset_config("path: sub\nnames: {0: a, 1: b}\ntrain: images/t\nd_max: 5\n",
                                 tmp.str(), "d.yaml");
  CHECK(y8.names == std::vector<std::string>{"a", "b"});
  CHECK(y8.split_path("train") == (tmp.path / "sub/images/t").lexically_normal().string());
}

TEST_CASE("meta csv: parse, problems, round trip", "[data][formats]") {
  Diagnostics diag;
  diag.set_quiet(true);
  auto m = parse_meta("condition,image,camera_height\nsteady,a.jpg,3.5\ndynamic,b.png,\n"
                      "x,c.jpg,abc\nonly,two\n",
                      "m.csv", &diag);
  REQUIRE(m.size() == 2);
  CHECK(m["a"].camera_height == 3.5f);
  CHECK(m["a"].condition == "steady");
  CHECK(m["b"].camera_height == -1);
  REQUIRE(diag.count() == 2);
  CHECK(diag.issues()[0].line == 4);
  CHECK(diag.issues()[1].line == 5);
  auto text = format_meta({{"a.jpg", 2, "steady"}});
  CHECK(text == "image,camera_height,condition\na.jpg,2,steady\n");
}

TEST_CASE("dataset folder: writer, scan, load, bad samples", "[data][formats]") {
  TempDir tmp("dsfolder");
  DatasetConfig c;
  c.names = {"thing"};
  c.d_max = 20;
  {
    DatasetWriter w(tmp.str(), c);
    for (int i = 0; i < 3; ++i) {
      Sample s;
      s.stem = "img" + std::to_string(i);
      s.image = cv::Mat(40, 60, CV_8UC3, cv::Scalar(10, 20, 30));
      Object o;
      o.cls = 0;
      o.box = {10, 5, 20, 10};
      o.distance = 1.5f + i;
      if (i == 1) o.polygon = {{10, 5}, {30, 5}, {20, 15}};
      s.objects = {o};
      s.camera_height = 2.0f + i;
      s.condition = i % 2 ? "dynamic" : "steady";
      w.add(i == 2 ? "val" : "train", s, i == 0 ? ".png" : ".jpg");
    }
    CHECK(w.count("train") == 2);
    w.finish();
  }
  auto cfg = read_dataset_config(tmp / "dataset.yaml");
  CHECK(cfg.splits.at("train") == "images/train");
  Dataset ds(cfg, "train");
  REQUIRE(ds.size() == 2);
  CHECK(ds.ref(0).stem == "img0");
  CHECK(ds.ref(1).labels == tmp / "labels/train/img1.txt");
  CHECK(ds.ref(1).camera_height == 3.0f);
  CHECK(ds.ref(1).condition == "dynamic");
  auto s1 = ds.load(1);
  REQUIRE(s1);
  CHECK(s1->image.size() == cv::Size(60, 40));
  REQUIRE(s1->objects.size() == 1);
  CHECK(s1->objects[0].box.x == Approx(10).margin(1e-3));
  CHECK(s1->objects[0].distance == 2.5f);
  CHECK(s1->objects[0].polygon.size() == 3);
  auto s0 = ds.load(0);
  REQUIRE(s0);
  CHECK(s0->objects[0].polygon.empty());
  CHECK(Dataset::open(tmp.str(), "val").size() == 1);

  // Corrupt image, bad label: warnings, sample skipped.
  write(tmp / "images/train/img0.png", "not a png");
  write(tmp / "labels/train/img1.txt", "0 0.5 0.5 0.1 0.1 -7\n");
  Diagnostics diag;
  diag.set_quiet(true);
  CHECK_FALSE(ds.load(0, &diag));
  CHECK_FALSE(ds.load(1, &diag));
  REQUIRE(diag.count() == 2);
  CHECK(diag.issues()[0].file == tmp / "images/train/img0.png");
  CHECK(diag.issues()[1].file == tmp / "labels/train/img1.txt");
  CHECK(diag.issues()[1].line == 1);
  fs::remove(tmp / "images/train/img0.png");
  CHECK_FALSE(ds.load(0, &diag));
  REQUIRE(diag.count() == 3);
  const auto third = diag.issues()[1];  // sorted by file: both img0.png issues come first, in recorded order
  CHECK(third.file == tmp / "images/train/img0.png");
  CHECK(third.message.find("missing") != std::string::npos);
  CHECK_THROWS_AS(ds.load(0), omnidist::InputError);
}

TEST_CASE("sibling paths follow the YOLO rule", "[data][formats]") {
  CHECK(sibling_path("/d/images/train/a.jpg", "labels") == "/d/labels/train/a.txt");
  CHECK(sibling_path("/images/d/images/x/a.b.png", "polygons") == "/images/d/polygons/x/a.b.txt");
  CHECK(sibling_path("/d/pics/a.jpg", "labels") == "/d/pics/a.txt");
}

TEST_CASE("rotated box to axis-aligned box", "[data][coco]") {
  std::vector<cv::Point2f> c;
  auto b = rotated_box_bounds(100, 50, 40, 10, 90, &c);
  CHECK(b.x == Approx(95).margin(1e-4));
  CHECK(b.width == Approx(10).margin(1e-4));
  CHECK(b.y == Approx(30).margin(1e-4));
  CHECK(b.height == Approx(40).margin(1e-4));
  // 30°: half extents |w/2 cos| + |h/2 sin| and |w/2 sin| + |h/2 cos|.
  auto r = rotated_box_bounds(0, 0, 40, 10, 30);
  CHECK(r.width == Approx(2 * (20 * std::cos(M_PI / 6) + 5 * 0.5)).margin(1e-4));
  CHECK(r.height == Approx(2 * (20 * 0.5 + 5 * std::cos(M_PI / 6))).margin(1e-4));
  // Positive angle turns counter-clockwise on screen: the (+w/2, 0) end goes up.
  auto c30 = rotated_box_bounds(0, 0, 40, 0.001f, 30, &c);
  CHECK(c[1].y < 0);
  CHECK(c[1].x > 0);
  (void)c30;
}

TEST_CASE("COCO image sizes beyond int are named problems (fuzzer finding: the cast was UB)", "[data][coco][robust]") {
  const std::string json = R"({"images": [{"id": 1, "file_name": "a.jpg", "width": 6.33e117, "height": 64},
                                          {"id": 2, "file_name": "b.jpg", "width": 64, "height": -3},
                                          {"id": 3, "file_name": "c.jpg", "width": 64, "height": 64}],
    "categories": [{"id": 1, "name": "person"}], "annotations": []})";
  Diagnostics diag;
  diag.set_quiet(true);
  auto set = parse_coco(json, "ann.json", "imgs", {}, &diag);
  REQUIRE(set.images.size() == 1);
  CHECK(set.images[0].sample.stem == "c");
  REQUIRE(diag.count() == 2);
  CHECK(diag.issues()[0].message.find("image entry 1") != std::string::npos);
  CHECK(diag.issues()[0].message.find("width and height") != std::string::npos);
  CHECK_THROWS_WITH(parse_coco(json, "ann.json", "imgs"), Catch::Contains("ann.json"));
  // Ids beyond int64 (category_id 1.6e126 was cast first): named problems too.
  const std::string ids = R"({"images": [{"id": 1e300, "file_name": "a.jpg", "width": 64, "height": 64}],
    "categories": [{"id": 1, "name": "person"}],
    "annotations": [{"id": 5, "image_id": 1e300, "category_id": 1.55e126, "bbox": [1, 1, 4, 4]}]})";
  Diagnostics d2;
  d2.set_quiet(true);
  auto s2 = parse_coco(ids, "ann.json", "imgs", {}, &d2);
  REQUIRE(d2.count() == 1);
  CHECK(d2.issues()[0].message.find("unknown category_id") != std::string::npos);
  CHECK_THROWS_WITH(parse_coco(R"({"images": [], "annotations": [], "categories": [{"id": 1e200}]})", "ann.json", "imgs"),
                    Catch::Contains("integer id"));
}

TEST_CASE("COCO import with rotated_box and distance", "[data][coco]") {
  TempDir tmp("coco");
  fs::create_directories(tmp.path / "src/train");
  cv::imwrite(tmp / "src/train/f1.jpg", cv::Mat(100, 200, CV_8UC3, cv::Scalar::all(50)));
  cv::imwrite(tmp / "src/train/f2.jpg", cv::Mat(100, 200, CV_8UC3, cv::Scalar::all(90)));
  const std::string json = R"({
    "images": [{"id": 1, "file_name": "f1.jpg", "width": 200, "height": 100, "camera_height": 4.5},
               {"id": 2, "file_name": "f2.jpg", "width": 200, "height": 100},
               {"id": 3, "file_name": "f3.jpg", "width": 200, "height": 100}],
    "categories": [{"id": 7, "name": "person"}, {"id": 3, "name": "bike"}],
    "annotations": [
      {"id": 10, "image_id": 1, "category_id": 7, "bbox": [0, 0, 1, 1],
       "rotated_box": [100, 50, 40, 10, 90], "distance": 12.5, "iscrowd": 0},
      {"id": 11, "image_id": 1, "category_id": 3, "bbox": [10, 10, 20, 30]},
      {"id": 12, "image_id": 1, "category_id": 7, "bbox": [10, 10, 5, 5], "iscrowd": 1},
      {"id": 13, "image_id": 2, "category_id": 7, "bbox": [10, 10, 5, 5], "distance": -4},
      {"id": 14, "image_id": 3, "category_id": 7, "bbox": [10, 10, 5, 5]}
    ]})";
  write(tmp / "src/instances_train.json", json);

  Diagnostics diag;
  diag.set_quiet(true);
  auto set = read_coco(tmp / "src/instances_train.json", tmp / "src/train", {}, &diag);
  CHECK(set.names == std::vector<std::string>{"bike", "person"});  // by category id
  CHECK(set.skipped_crowd == 1);
  REQUIRE(diag.count() == 1);  // negative distance: image 2 left out
  CHECK(diag.issues()[0].message.find("annotation 13") != std::string::npos);
  REQUIRE(set.images.size() == 2);
  const auto& im = set.images[0].sample;
  REQUIRE(im.objects.size() == 2);
  CHECK(im.objects[0].cls == 1);
  CHECK(im.objects[0].box.x == Approx(95).margin(1e-3));
  CHECK(im.objects[0].box.height == Approx(40).margin(1e-3));
  CHECK(im.objects[0].angle == 90);
  CHECK(im.objects[0].distance == 12.5f);
  CHECK(im.objects[0].polygon.size() == 4);
  CHECK(im.objects[1].distance == -1);
  CHECK(im.camera_height == 4.5f);

  DatasetConfig base;
  base.d_max = 36;
  diag.clear();
  auto cfg = import_coco({{"train", {tmp / "src/instances_train.json", tmp / "src/train"}}},
                         tmp / "out", base, {}, &diag);
  CHECK(cfg.names.size() == 2);
  CHECK(diag.count() == 2);  // the distance again, and f3.jpg missing
  auto ds = Dataset::open(tmp / "out", "train");
  REQUIRE(ds.size() == 1);
  auto s = ds.load(0);
  REQUIRE(s);
  REQUIRE(s->objects.size() == 2);
  CHECK(s->objects[0].box.x == Approx(95).margin(1e-2));
  CHECK(s->objects[0].box.width == Approx(10).margin(1e-2));
  CHECK(s->objects[0].distance == 12.5f);
  CHECK(s->objects[0].polygon.size() == 4);  // the rotated rectangle, kept as a polygon
  CHECK(s->camera_height == 4.5f);
  CHECK(read_dataset_config(tmp / "out").names == cfg.names);
}
