// Synthetic generator: determinism, boxes vs silhouettes, exact distance labels
// and the geometric baseline reproducing them on the unperturbed loaf preset.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "data_test_util.hpp"
#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/data/dataset_config.hpp"
#include "omnidist/data/labels.hpp"
#include "omnidist/data/meta.hpp"
#include "omnidist/data/synth.hpp"
#include "omnidist/geometry/calibration.hpp"
#include "omnidist/geometry/foot_point.hpp"

using namespace omnidist;
using namespace omnidist::data;
namespace fs = std::filesystem;

namespace {
SynthOptions small(const std::string& preset, const std::string& out, int n = 4) {
  SynthOptions o;
  o.preset = preset;
  o.n = n;
  o.seed = 7;
  o.imgsz = 128;
  o.out = out;
  o.progress = false;
  return o;
}

std::map<std::string, std::string> all_files(const fs::path& root) {
  std::map<std::string, std::string> m;
  for (auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file()) m[fs::relative(e.path(), root).string()] = read_file(e.path().string());
  return m;
}
}  // namespace

TEST_CASE("synth: same seed gives identical files whatever the thread count", "[data][synth]") {
  test::TempDir a("synth-a"), b("synth-b"), c("synth-c");
  SynthOptions o = small("ulm", a.str(), 5);
  o.workers = 1;
  generate_synth_dataset(o);
  o.out = b.str();
  o.workers = 2;
  generate_synth_dataset(o);
  auto fa = all_files(a.path), fb = all_files(b.path);
  CHECK(fa.size() == 2 + 3 + 5 * 3);  // 2 yamls + meta + (image, label, polygon) per image
  CHECK(fa == fb);
  o.out = c.str();
  o.seed = 8;
  generate_synth_dataset(o);
  auto fc = all_files(c.path);
  CHECK(fc["images/train/000000.png"] != fa["images/train/000000.png"]);
}

TEST_CASE("synth: dataset folder layout", "[data][synth]") {
  test::TempDir d("synth-layout");
  SynthOptions o = small("boat", d.str(), 12);
  auto sum = generate_synth_dataset(o);
  CHECK(sum.images == 12);
  CHECK(sum.per_split == std::vector<int>{10, 1, 1});  // index % 10: 0-7 train, 8 val, 9 test
  DatasetConfig cfg = read_dataset_config(d / "dataset.yaml");
  CHECK(cfg.names == std::vector<std::string>{"boat", "buoy"});
  CHECK(cfg.d_max == 300);
  CHECK(cfg.projection == "fisheye");
  CHECK(cfg.info.at("preset") == "boat");
  geometry::Calibration cal = geometry::read_calibration(cfg.calibration_path());
  CHECK(cal.camera_height == 6.0);
  CHECK(cal.cx == 64);
  CHECK(cal.lens.model() == geometry::LensModel::Equisolid);
  CHECK(fs::exists(d / "images/val/000008.png"));
  CHECK(fs::exists(d / "polygons/test/000009.txt"));
  auto meta = read_meta(d / "meta/train.csv");
  REQUIRE(meta.size() == 10);
  std::set<std::string> conditions;
  for (auto& [stem, row] : meta) {
    conditions.insert(row.condition);
    CHECK(row.camera_height != 6.0f);  // heave: each image off the nominal height
    CHECK(std::abs(row.camera_height - 6.0f) < 1.01f);
  }
  CHECK(conditions == std::set<std::string>{"dynamic", "steady"});
  CHECK_THROWS_WITH(synth_preset("lake", 128), Catch::Contains("unknown preset 'lake'"));
}

TEST_CASE("synth: boxes are the tight boxes of the rendered silhouettes", "[data][synth]") {
  for (std::string preset : {"loaf", "ulm", "boat"}) {
    INFO(preset);
    auto p = synth_preset(preset, 192);
    SynthOptions o = small(preset, "", 1);
    o.imgsz = 192;
    int checked = 0;
    for (int i = 0; i < 3; ++i) {
      SynthScene s = sample_synth_scene(p, o, i);
      SynthRendered r = render_synth_scene(s, 2, true);
      for (auto& ob : r.objects) {
        cv::Mat nz;
        cv::findNonZero(ob.coverage, nz);
        cv::Rect m = cv::boundingRect(nz);
        // Every pixel the object covers lies in its box, and the box is tight.
        CHECK(std::floor(ob.box.x1) == m.x);
        CHECK(std::floor(ob.box.y1) == m.y);
        CHECK(std::ceil(ob.box.x2) == m.x + m.width);
        CHECK(std::ceil(ob.box.y2) == m.y + m.height);
        int samples = int(cv::sum(ob.coverage)[0]);
        CHECK(samples == ob.visible_samples);
        // The outline stays inside the box (pixel centres of the silhouette).
        REQUIRE(ob.polygon.size() >= 1);
        cv::Rect2f pb = polygon_bounds(ob.polygon);
        CHECK(pb.x >= ob.box.x1 - 1e-4);
        CHECK(pb.y >= ob.box.y1 - 1e-4);
        CHECK(pb.x + pb.width <= ob.box.x2 + 1e-4);
        CHECK(pb.y + pb.height <= ob.box.y2 + 1e-4);
        ++checked;
      }
    }
    CHECK(checked > 0);
  }
}

TEST_CASE("synth: distance labels are the analytic contact distances", "[data][synth]") {
  for (std::string preset : {"loaf", "ulm", "boat"}) {
    INFO(preset);
    test::TempDir d("synth-dist");
    SynthOptions o = small(preset, d.str(), 3);
    generate_synth_dataset(o);
    auto p = synth_preset(preset, o.imgsz);
    for (int i = 0; i < o.n; ++i) {
      SynthScene s = sample_synth_scene(p, o, i);
      for (auto& ob : s.objects) {
        CHECK(ob.distance == Approx(ob.contact.norm()).epsilon(1e-12));
        CHECK(ob.distance <= p.d_max);
        // The contact is the nearest point of the grounded footprint: check by sampling.
        double best = 1e9;
        for (auto& part : ob.parts) {
          if (!part.grounded) continue;
          for (int a = 0; a <= 200; ++a)
            for (int b = 0; b <= 200; ++b) {
              Eigen::Vector2d q;
              if (part.shape == SynthShape::Box) {
                double lx = part.half_length * (2.0 * a / 200 - 1), ly = part.half_width * (2.0 * b / 200 - 1);
                q = part.centre + Eigen::Vector2d(std::cos(part.yaw) * lx - std::sin(part.yaw) * ly,
                                                  std::sin(part.yaw) * lx + std::cos(part.yaw) * ly);
              } else {
                double rr = part.radius * a / 200, ph = 2 * 3.14159265358979 * b / 200;
                q = part.centre + rr * Eigen::Vector2d(std::cos(ph), std::sin(ph));
              }
              best = std::min(best, q.norm());
            }
        }
        CHECK(ob.distance <= best + 1e-9);
        CHECK(ob.distance == Approx(best).margin(0.02));
      }
      // The label file holds the visible objects' distances, in scene order.
      SynthRendered r = render_synth_scene(s, o.supersample);
      auto split = std::vector<std::string>{"train", "val", "test"}[synth_split(i)];
      auto labels = read_labels(d / ("labels/" + split + "/" + synth_stem(i) + ".txt"),
                                cv::Size(o.imgsz, o.imgsz));
      REQUIRE(labels);
      REQUIRE(labels->size() == r.objects.size());
      for (size_t k = 0; k < labels->size(); ++k) {
        CHECK((*labels)[k].distance == Approx(s.objects[r.objects[k].scene_index].distance).epsilon(1e-5));
        CHECK((*labels)[k].cls == r.objects[k].cls);
        CHECK((*labels)[k].box.x == Approx(r.objects[k].box.x1).margin(1e-3));
      }
    }
  }
}

TEST_CASE("synth: loaf without perturbation — the foot-point rule on calibration.yaml reproduces the labels",
          "[data][synth]") {
  // Relative errors of the foot-point distance from the dataset's own calibration.
  auto geo_errors = [](const SynthOptions& o) {
    auto cal = geometry::read_calibration(o.out + "/calibration.yaml");
    geometry::Camera cam = cal.camera();
    std::vector<double> rel;
    for (int i = 0; i < o.n; ++i) {
      auto split = std::vector<std::string>{"train", "val", "test"}[synth_split(i)];
      auto labels = read_labels(o.out + "/labels/" + split + "/" + synth_stem(i) + ".txt",
                                cv::Size(o.imgsz, o.imgsz));
      REQUIRE(labels);
      for (auto& ob : *labels) {
        geometry::PixelBox b{ob.box.x, ob.box.y, ob.box.x + ob.box.width, ob.box.y + ob.box.height};
        auto dist = geometry::foot_point_distance(b, cam);
        REQUIRE(dist);
        rel.push_back(std::abs(*dist - ob.distance) / ob.distance);
      }
    }
    std::sort(rel.begin(), rel.end());
    return rel;
  };
  auto mean = [](const std::vector<double>& v) {
    double m = 0;
    for (double x : v) m += x / v.size();
    return m;
  };
  test::TempDir d("synth-geo");
  SynthOptions o = small("loaf", d.str(), 10);
  o.imgsz = 256;
  o.perturb = 0;
  generate_synth_dataset(o);
  auto rel = geo_errors(o);
  REQUIRE(rel.size() >= 30);
  INFO("mean " << mean(rel) << " median " << rel[rel.size() / 2] << " p90 " << rel[rel.size() * 9 / 10]);
  CHECK(mean(rel) < 0.04);
  CHECK(rel[rel.size() / 2] < 0.04);
  CHECK(rel[rel.size() * 9 / 10] < 0.08);
  // With the default perturbation (heights 2-8 m, tilt, principal point) the
  // nominal calibration is clearly worse.
  test::TempDir e("synth-geo-p");
  o.out = e.str();
  o.perturb = 1;
  generate_synth_dataset(o);
  CHECK(mean(geo_errors(o)) > 2 * mean(rel));
  auto meta = read_meta(e / "meta/train.csv");
  for (auto& [stem, row] : meta) {
    CHECK(row.camera_height >= 2.0f);
    CHECK(row.camera_height <= 8.0f);
  }
}

TEST_CASE("synth: the renderer projects exactly like the geometry API", "[data][synth]") {
  auto p = synth_preset("loaf", 256);
  for (double pitch_deg : {0.0, 4.0}) {
    INFO("pitch " << pitch_deg);
    geometry::Pose pose;
    pose.height = 5.0;
    pose.pitch = pitch_deg * 3.14159265358979 / 180;
    for (double d : {2.0, 6.0, 15.0}) {
      SynthScene s;
      s.camera = geometry::Camera(p.nominal.lens, p.nominal.cx, p.nominal.cy, 256, 256, pose);
      SynthPart leg;
      leg.shape = SynthShape::Cylinder;
      leg.centre = Eigen::Vector2d(d + 0.19, 0);
      leg.radius = 0.19;
      leg.z0 = 0;
      leg.z1 = 1.7;
      leg.grounded = true;
      SynthObject ob;
      ob.parts = {leg};
      ob.contact = footprint_contact(ob.parts);
      ob.distance = ob.contact.norm();
      CHECK(ob.distance == Approx(d));
      s.objects = {ob};
      SynthRendered r = render_synth_scene(s, 4);
      REQUIRE(r.objects.size() == 1);
      const auto& box = r.objects[0].box;
      // The contact point seen through the camera sits on the box's near edge.
      auto px = s.camera.world_to_pixel(Eigen::Vector3d(d, 0, pose.height));
      REQUIRE(px);
      CHECK(px->x() == Approx(box.x1).margin(0.3));
      CHECK(px->y() > box.y1);
      CHECK(px->y() < box.y2);
      if (pitch_deg == 0) {
        // Level: the foot-point rule recovers the distance up to the 1/4 px sampling.
        auto est = geometry::foot_point_distance(box, s.camera);
        double slope = pose.height / std::pow(std::cos(std::atan(d / pose.height)), 2) /
                       p.nominal.lens.dradius(std::atan(d / pose.height));  // m per px
        CHECK(*est == Approx(d).margin(0.3 * slope));
      }
    }
  }
}

TEST_CASE("synth: a non-empty --out is refused unless --overwrite, which replaces the dataset", "[data][synth]") {
  test::TempDir d("synth-over");
  const fs::path root = d.path;
  SynthOptions o = small("ulm", d.str(), 10);
  generate_synth_dataset(o);
  o.n = 4;
  CHECK_THROWS_WITH(generate_synth_dataset(o), Catch::Contains("--out is not empty") && Catch::Contains("--overwrite"));
  std::ofstream(root / "notes.txt") << "mine\n";
  o.overwrite = true;
  generate_synth_dataset(o);
  size_t images = 0;
  for (const char* split : {"train", "val", "test"})
    if (fs::exists(root / "images" / split))
      for (auto& e : fs::directory_iterator(root / "images" / split)) images += e.is_regular_file();
  CHECK(images == 4);                       // not 10: the old images are gone
  CHECK(fs::exists(root / "notes.txt"));    // what synth did not write stays
}
