#include <catch2/catch.hpp>

#include <opencv2/imgproc.hpp>

#include "data/data_test_util.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/data/letterbox.hpp"
#include "omnidist/data/transforms.hpp"

using namespace omnidist::data;
using omnidist::data::test::mask_box;

namespace {

// A sample whose image is a mask: one filled ellipse per object, each in its
// own channel (up to 3), so the transformed image tells where each object went.
Sample shapes(cv::Size size, bool polygons) {
  Sample s;
  s.image = cv::Mat::zeros(size, CV_8UC3);
  const cv::Point centres[3] = {{size.width / 4, size.height / 3},
                                {size.width * 2 / 3, size.height / 2},
                                {size.width / 2, size.height * 4 / 5}};
  const cv::Size axes[3] = {{size.width / 10, size.height / 20},
                            {size.width / 16, size.height / 8},
                            {size.width / 12, size.height / 14}};
  const int angles[3] = {20, -35, 70};
  for (int k = 0; k < 3; ++k) {
    std::vector<cv::Point> poly;
    cv::ellipse2Poly(centres[k], axes[k], angles[k], 0, 360, 4, poly);
    cv::Mat ch = cv::Mat::zeros(size, CV_8UC1);
    cv::fillConvexPoly(ch, poly, cv::Scalar(255), cv::LINE_8);
    cv::Mat planes[3];
    cv::split(s.image, planes);
    planes[k] = ch;
    cv::merge(planes, 3, s.image);
    Object o;
    o.cls = k;
    o.box = mask_box(ch);
    o.distance = 3.5f + 10 * k;
    if (polygons) {
      // The silhouette: the mask's outer contour in continuous coordinates
      // (pixel corners), so its bounds equal the mask's box.
      std::vector<std::vector<cv::Point>> cont;
      cv::findContours(ch, cont, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
      for (auto& p : cont[0])
        for (auto d : {cv::Point2f(0, 0), cv::Point2f(1, 0), cv::Point2f(0, 1), cv::Point2f(1, 1)})
          o.polygon.push_back(cv::Point2f(float(p.x), float(p.y)) + d);
    }
    s.objects.push_back(o);
  }
  return s;
}

cv::Mat channel(const cv::Mat& img, int k) {
  cv::Mat planes[3];
  cv::split(img, planes);
  return planes[k];
}

void check_boxes_on_masks(const Sample& s, float tol, bool tight) {
  for (const auto& o : s.objects) {
    auto m = mask_box(channel(s.image, o.cls));
    INFO("object " << o.cls << " box " << o.box << " mask " << m);
    CHECK(o.distance == Approx(3.5f + 10 * o.cls));
    if (tight) {
      CHECK(std::abs(o.box.x - m.x) <= tol);
      CHECK(std::abs(o.box.y - m.y) <= tol);
      CHECK(std::abs(o.box.x + o.box.width - m.x - m.width) <= tol);
      CHECK(std::abs(o.box.y + o.box.height - m.y - m.height) <= tol);
    } else {  // corner boxes contain the object
      CHECK(o.box.x <= m.x + tol);
      CHECK(o.box.y <= m.y + tol);
      CHECK(o.box.x + o.box.width >= m.x + m.width - tol);
      CHECK(o.box.y + o.box.height >= m.y + m.height - tol);
    }
  }
}

}  // namespace

TEST_CASE("letterbox geometry as YOLOv7", "[data][letterbox]") {
  LetterboxOptions o;
  o.target = {512, 512};
  LetterboxInfo li;
  cv::Mat img(300, 600, CV_8UC3, cv::Scalar::all(7));
  cv::Mat out = letterbox(img, o, &li);
  CHECK(out.size() == cv::Size(512, 512));
  CHECK(li.resized == cv::Size(512, 256));
  CHECK(li.pad_x == 0);
  CHECK(li.pad_y == 128);
  CHECK(out.at<cv::Vec3b>(0, 0) == cv::Vec3b(114, 114, 114));
  CHECK(out.at<cv::Vec3b>(511, 0) == cv::Vec3b(114, 114, 114));
  CHECK(out.at<cv::Vec3b>(256, 256) == cv::Vec3b(7, 7, 7));
  auto p = li.forward(cv::Point2f(600, 300));
  CHECK(p.x == Approx(512));
  CHECK(p.y == Approx(384));
  auto q = li.backward(p);
  CHECK(q.x == Approx(600));
  CHECK(q.y == Approx(300));
  // Minimal padding: only to a stride multiple, half each side (odd → bottom/right +1).
  o.minimal = true;
  o.stride = 32;
  auto lm = letterbox_geometry({600, 310}, o);
  CHECK(lm.resized == cv::Size(512, 265));
  CHECK(lm.output == cv::Size(512, 288));
  CHECK(lm.pad_y == 11);  // 23 px: 11 top, 12 bottom
  // No scale-up.
  o.minimal = false;
  o.scaleup = false;
  auto ln = letterbox_geometry({100, 50}, o);
  CHECK(ln.resized == cv::Size(100, 50));
  CHECK(ln.pad_x == 206);
  CHECK(ln.pad_y == 231);
  auto c = compose(letterbox_geometry({1024, 1024}, {{512, 512}}), ln);
  CHECK(c.scale_x == Approx(0.5));
  CHECK(c.forward(cv::Point2f(0, 0)).x == Approx(206));
}

TEST_CASE("rotation about the principal point keeps boxes on objects", "[data][transforms]") {
  TransformOptions o = TransformOptions::none();
  o.min_area_ratio = 0;
  for (bool poly : {true, false}) {
    for (double deg : {0.0, 37.0, 90.0, -120.0, 180.0}) {
      Sample s = shapes({200, 200}, poly);
      warp_sample(s, rotation_about({100, 100}, deg), o);
      INFO("polygon " << poly << " deg " << deg);
      REQUIRE(s.objects.size() == 3);
      bool exact = std::fmod(std::abs(deg), 90.0) == 0;
      check_boxes_on_masks(s, 2.0f, poly || exact);
    }
  }
  // Off-centre principal point.
  Sample s = shapes({240, 200}, true);
  warp_sample(s, rotation_about({130.5f, 96.f}, 25), o);
  check_boxes_on_masks(s, 2.0f, true);
}

TEST_CASE("flips about the principal point", "[data][transforms]") {
  TransformOptions o = TransformOptions::none();
  for (auto [lr, ud] : {std::pair{true, false}, {false, true}, {true, true}}) {
    Sample s = shapes({160, 120}, false);
    auto before = s.objects;
    warp_sample(s, flip_about({80, 60}, lr, ud), o);  // image centre: exact cv::flip
    check_boxes_on_masks(s, 0.01f, true);
    CHECK(s.objects[0].box.width == before[0].box.width);
  }
  Sample s = shapes({160, 120}, true);
  warp_sample(s, flip_about({70, 64}, true, true), o);  // off-centre: a warp
  check_boxes_on_masks(s, 1.5f, true);
}

TEST_CASE("random perspective and the full pipeline keep boxes and distances",
          "[data][transforms]") {
  TransformOptions o;
  o.rotate = 180;
  o.fliplr = 0.5f;
  o.flipud = 0.5f;
  o.hsv_h = o.hsv_s = o.hsv_v = 0;  // keep the masks binary
  o.min_area_ratio = 0;
  for (uint64_t seed = 0; seed < 6; ++seed) {
    Rng rng(seed);
    Sample s = shapes({256, 256}, true);
    augment(s, {128, 128}, false, o, rng);
    INFO("seed " << seed);
    check_boxes_on_masks(s, 2.0f, true);
  }
  TransformOptions p = TransformOptions::none();
  p.degrees = 10, p.scale = 0.2f, p.shear = 5, p.translate = 0.05f, p.perspective = 0.0002f;
  p.min_area_ratio = 0;
  for (uint64_t seed = 0; seed < 4; ++seed) {
    Rng rng(seed);
    Sample s = shapes({256, 256}, true);
    auto M = random_perspective_matrix({128, 128}, s.image.size(), p, rng);
    warp_sample(s, M, p);
    for (const auto& ob : s.objects) {
      auto m = mask_box(channel(s.image, ob.cls));
      if (m.area() > 0 && m.x > 0 && m.y > 0 && m.x + m.width < 256 && m.y + m.height < 256) {
        CHECK(std::abs(ob.box.x - m.x) <= 2.5f);
        CHECK(std::abs(ob.box.y + ob.box.height - m.y - m.height) <= 2.5f);
      }
      CHECK(ob.distance == Approx(3.5f + 10 * ob.cls));
    }
  }
}

TEST_CASE("objects rotated out of the frame are dropped", "[data][transforms]") {
  Sample s;
  s.image = cv::Mat::zeros(100, 100, CV_8UC3);
  Object o;
  o.box = {0, 0, 10, 10};
  s.objects = {o};
  TransformOptions t = TransformOptions::none();
  warp_sample(s, rotation_about({50, 50}, 45), t);  // the corner leaves the image
  CHECK(s.objects.empty());
}

TEST_CASE("equirect roll wraps boxes at the seam", "[data][transforms]") {
  TransformOptions o = TransformOptions::none();
  Sample s;
  s.image = cv::Mat::zeros(50, 100, CV_8UC3);
  cv::rectangle(s.image, cv::Rect(80, 10, 15, 20), cv::Scalar(255, 0, 0), cv::FILLED);
  Object a;
  a.cls = 0, a.box = {80, 10, 15, 20}, a.distance = 4;
  s.objects = {a};
  roll_sample(s, 10, o);  // 80..95 → 90..105: split into 90..100 and 0..5
  REQUIRE(s.objects.size() == 2);
  CHECK(s.objects[0].box.x == Approx(90));
  CHECK(s.objects[0].box.width == Approx(10));
  CHECK(s.objects[1].box.x == Approx(0));
  CHECK(s.objects[1].box.width == Approx(5));
  CHECK(s.objects[1].distance == 4);
  CHECK(s.image.at<cv::Vec3b>(20, 2)[0] == 255);
  CHECK(s.image.at<cv::Vec3b>(20, 92)[0] == 255);
  CHECK(s.image.at<cv::Vec3b>(20, 85)[0] == 0);
  // Rolling back joins the two pieces into one box again.
  roll_sample(s, -10, o);
  REQUIRE(s.objects.size() == 1);
  CHECK(s.objects[0].box.x == Approx(80));
  CHECK(s.objects[0].box.width == Approx(15));
  // Full pipeline for equirect input: roll + flip, boxes on the mask.
  TransformOptions e = TransformOptions::none();
  e.roll = 1, e.fliplr = 0.5f, e.min_area_ratio = 0;
  for (uint64_t seed = 0; seed < 5; ++seed) {
    Rng rng(seed);
    Sample t = shapes({200, 100}, false);
    augment(t, {100, 50}, true, e, rng);
    for (const auto& ob : t.objects) {
      cv::Mat m = channel(t.image, ob.cls)(cv::Rect(cv::Rect2f(ob.box)));
      CHECK(cv::countNonZero(m) > 0);
      CHECK(ob.distance == Approx(3.5f + 10 * ob.cls));
    }
    // Every mask pixel is covered by a box of its object.
    for (int k = 0; k < 3; ++k) {
      cv::Mat ch = channel(t.image, k).clone();
      for (const auto& ob : t.objects)
        if (ob.cls == k) ch(cv::Rect(cv::Rect2f(ob.box)) & cv::Rect(0, 0, 200, 100)) = 0;
      CHECK(cv::countNonZero(ch) == 0);
    }
  }
}

TEST_CASE("HSV jitter changes colour only and is deterministic", "[data][transforms]") {
  cv::Mat img(32, 32, CV_8UC3, cv::Scalar(40, 120, 200));
  cv::Mat a = img.clone(), b = img.clone();
  Rng r1(5), r2(5);
  hsv_jitter(a, 0.015f, 0.7f, 0.4f, r1);
  hsv_jitter(b, 0.015f, 0.7f, 0.4f, r2);
  CHECK(cv::norm(a, b, cv::NORM_INF) == 0);
  CHECK(cv::norm(a, img, cv::NORM_INF) > 0);
}

TEST_CASE("mosaic places four images and their boxes", "[data][transforms]") {
  TransformOptions o = TransformOptions::none();
  o.min_area_ratio = 0;
  Sample parts[4];
  for (int i = 0; i < 4; ++i) parts[i] = shapes({128, 128}, i % 2 == 0);
  Rng rng(3);
  Sample m = mosaic4({&parts[0], &parts[1], &parts[2], &parts[3]}, 128, o, rng);
  CHECK(m.image.size() == cv::Size(128, 128));
  CHECK_FALSE(m.objects.empty());
  for (const auto& ob : m.objects) {
    CHECK(ob.box.x >= 0);
    CHECK(ob.box.y >= 0);
    CHECK(ob.box.x + ob.box.width <= 128.001f);
    CHECK(ob.box.y + ob.box.height <= 128.001f);
    cv::Mat roi = channel(m.image, ob.cls)(cv::Rect(cv::Rect2f(ob.box)) & cv::Rect(0, 0, 128, 128));
    CHECK(cv::countNonZero(roi > 127) > 0);
    CHECK(ob.distance == Approx(3.5f + 10 * ob.cls));
  }
}

TEST_CASE("transform options from the hyp section", "[data][transforms]") {
  auto cfg = omnidist::Config::from_string(
      "hyp: {rotate: 180, fliplr: 0.25, flipud: 0.5, hsv_h: 0.01, scale: 0, translate: 0, roll: 1}\n");
  auto o = TransformOptions::from_config(cfg);
  CHECK(o.rotate == 180);
  CHECK(o.fliplr == 0.25f);
  CHECK(o.flipud == 0.5f);
  CHECK(o.hsv_h == 0.01f);
  CHECK(o.hsv_s == 0.7f);  // absent: default
  CHECK(o.roll == 1);
  CHECK(o.any_geometric());
  auto none = TransformOptions::none();
  CHECK_FALSE(none.any_geometric());
  CHECK(none.hsv_v == 0);
  // Defaults are fisheye-safe: no scale, shear, translation, perspective, mosaic.
  TransformOptions d;
  CHECK(d.scale == 0);
  CHECK(d.translate == 0);
  CHECK(d.shear == 0);
  CHECK(d.perspective == 0);
  CHECK(d.mosaic == 0);
}
