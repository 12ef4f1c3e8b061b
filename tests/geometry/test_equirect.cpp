// Fisheye <-> equirect maps and box transforms, checked against remapped masks.
#include <catch2/catch.hpp>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "omnidist/geometry/equirect.hpp"

using namespace omnidist::geometry;
static constexpr double kPi = 3.14159265358979323846;

namespace {
const double kThetaMax = 100 * kPi / 180;
Camera fisheye_cam() { return Camera(Lens::equidistant(200 / kThetaMax), 200, 200, 400, 400); }

cv::Mat box_mask(const PixelBox& b, int w, int h) {
  cv::Mat m(h, w, CV_8U, cv::Scalar(0));
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i)
      if (b.contains(i + 0.5, j + 0.5)) m.at<uint8_t>(j, i) = 255;
  return m;
}

// Tight box of the nonzero pixels of `m` among columns [c0, c1) (edge coordinates).
PixelBox mask_box(const cv::Mat& m, int c0 = 0, int c1 = -1) {
  if (c1 < 0) c1 = m.cols;
  PixelBox b{1e9, 1e9, -1e9, -1e9};
  for (int j = 0; j < m.rows; ++j)
    for (int i = c0; i < c1; ++i)
      if (m.at<uint8_t>(j, i) >= 128) {
        b.x1 = std::min(b.x1, double(i));
        b.y1 = std::min(b.y1, double(j));
        b.x2 = std::max(b.x2, i + 1.0);
        b.y2 = std::max(b.y2, j + 1.0);
      }
  return b;
}

// Equirect mask of a fisheye box at `scale` times the resolution, by mapping
// every equirect pixel centre back into the fisheye (the exact region).
cv::Mat exact_mask(const EquirectMapper& m, const PixelBox& b, int scale) {
  cv::Mat out(m.height() * scale, m.width() * scale, CV_8U, cv::Scalar(0));
  for (int j = 0; j < out.rows; ++j)
    for (int i = 0; i < out.cols; ++i) {
      auto p = m.equirect_to_fisheye({(i + 0.5) / scale, (j + 0.5) / scale});
      if (p && b.contains(p->x, p->y)) out.at<uint8_t>(j, i) = 255;
    }
  return out;
}
}  // namespace

TEST_CASE("equirect point maps invert each other", "[geometry][equirect]") {
  EquirectMapper m(fisheye_cam(), {720, 360, 0.0, kThetaMax});
  for (double x : {30.0, 120.5, 210.0, 333.3, 390.0})
    for (double y : {15.0, 99.0, 200.0, 260.7, 380.0}) {
      auto q = m.fisheye_to_equirect({x, y});
      REQUIRE(q);  // the lens (equidistant up to 180°) reaches past the image circle
      CHECK(q->x >= 0);
      CHECK(q->x < 720);
      auto p = m.equirect_to_fisheye(*q);
      CHECK(p->x == Approx(x).margin(1e-9));
      CHECK(p->y == Approx(y).margin(1e-9));
    }
  // Row = polar angle: θ = 45° is row 360·45/100.
  auto q = m.fisheye_to_equirect({200 + 200 * 0.45, 200});
  CHECK(q->y == Approx(162.0));
  CHECK(q->x == Approx(0.0).margin(1e-9));
  CHECK_FALSE(m.fisheye_to_equirect({200 + 200 / kThetaMax * kPi + 1, 200}));  // beyond 180°
  // +y in the fisheye is a quarter turn: column W/4.
  CHECK(m.fisheye_to_equirect({200, 300})->x == Approx(180.0));
}

TEST_CASE("equirect boxes match remapped binary masks", "[geometry][equirect]") {
  Camera cam = fisheye_cam();
  EquirectMapper m(cam, {720, 360, 0.0, kThetaMax});
  auto [mx, my] = m.equirect_maps();
  for (PixelBox b : {PixelBox{270, 120, 330, 170}, PixelBox{40, 60, 120, 110},
                     PixelBox{150, 300, 260, 360}, PixelBox{60, 230, 110, 330}}) {
    INFO(b.x1 << " " << b.y1 << " " << b.x2 << " " << b.y2);
    EquirectBox e = m.box_to_equirect(b);
    REQUIRE_FALSE(e.wraps(720));
    cv::Mat remapped;
    cv::remap(box_mask(b, 400, 400), remapped, mx, my, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
    PixelBox mb = mask_box(remapped);
    CHECK(e.x1 == Approx(mb.x1).margin(2.0));
    CHECK(e.x2 == Approx(mb.x2).margin(2.0));
    CHECK(e.y1 == Approx(mb.y1).margin(2.0));
    CHECK(e.y2 == Approx(mb.y2).margin(2.0));
    // Against the exact region at 4x resolution: within half a pixel (the
    // far corner is a cusp in (φ, θ) that the sampled mask only grazes).
    PixelBox xb = mask_box(exact_mask(m, b, 4));
    CHECK(e.x1 == Approx(xb.x1 / 4).margin(0.5));
    CHECK(e.x2 == Approx(xb.x2 / 4).margin(0.5));
    CHECK(e.y1 == Approx(xb.y1 / 4).margin(0.5));
    CHECK(e.y2 == Approx(xb.y2 / 4).margin(0.5));
    // Back to the fisheye: the region's box contains the original box.
    PixelBox back = m.box_to_fisheye(e);
    CHECK(back.x1 <= b.x1 + 1e-6);
    CHECK(back.y1 <= b.y1 + 1e-6);
    CHECK(back.x2 >= b.x2 - 1e-6);
    CHECK(back.y2 >= b.y2 - 1e-6);
  }
}

TEST_CASE("a box across the 0/2pi seam stays a narrow wrapped box", "[geometry][equirect]") {
  Camera cam = fisheye_cam();
  EquirectMapper m(cam, {720, 360, 0.0, kThetaMax});
  PixelBox b{300, 170, 360, 220};  // right of the centre, across the row y = cy
  EquirectBox e = m.box_to_equirect(b);
  CHECK(e.wraps(720));
  CHECK(e.x1 == Approx((2 * kPi + std::atan2(-30.0, 100.0)) / (2 * kPi) * 720).margin(1e-9));
  CHECK(e.x2 - 720 == Approx(std::atan2(20.0, 100.0) / (2 * kPi) * 720).margin(1e-9));
  CHECK(e.width() < 60);
  auto parts = split_at_seam(e, 720);
  REQUIRE(parts.size() == 2);
  CHECK(parts[0].x2 == 720);
  CHECK(parts[1].x1 == 0);

  auto [mx, my] = m.equirect_maps();
  cv::Mat remapped;
  cv::remap(box_mask(b, 400, 400), remapped, mx, my, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
  PixelBox right = mask_box(remapped, 360, 720), left = mask_box(remapped, 0, 360);
  CHECK(right.x2 == 720);
  CHECK(left.x1 == 0);
  CHECK(e.x1 == Approx(right.x1).margin(2.0));
  CHECK(e.x2 - 720 == Approx(left.x2).margin(2.0));
  CHECK(e.y1 == Approx(std::min(left.y1, right.y1)).margin(2.0));
  CHECK(e.y2 == Approx(std::max(left.y2, right.y2)).margin(2.0));
  // Back to the fisheye: the region crosses azimuth 0, so x2 is its outer radius.
  PixelBox back = m.box_to_fisheye(e);
  CHECK(back.x2 == Approx(200 + std::hypot(160.0, 30.0)).margin(1e-6));
  CHECK(back.x1 <= b.x1 + 1e-6);
}

TEST_CASE("a box over the principal point covers every azimuth", "[geometry][equirect]") {
  EquirectMapper m(fisheye_cam(), {720, 360, 0.0, kThetaMax});
  EquirectBox e = m.box_to_equirect({180, 190, 230, 260});
  CHECK(e.x1 == 0);
  CHECK(e.x2 == 720);
  CHECK(e.y1 == 0);
  CHECK(e.y2 == Approx(std::hypot(30.0, 60.0) / 200 * 360).margin(1e-9));
}

TEST_CASE("fisheye -> equirect -> fisheye images agree", "[geometry][equirect]") {
  Camera cam = fisheye_cam();
  EquirectMapper m(cam, {1440, 720, 0.0, kThetaMax});
  cv::Mat img(400, 400, CV_8UC3);
  for (int j = 0; j < 400; ++j)
    for (int i = 0; i < 400; ++i)
      img.at<cv::Vec3b>(j, i) = cv::Vec3b(uint8_t(i * 255 / 399), uint8_t(j * 255 / 399),
                                          uint8_t(128 + 100 * std::sin(i * 0.05) * std::cos(j * 0.04)));
  cv::Mat eq = m.to_equirect(img);
  CHECK(eq.size() == cv::Size(1440, 720));
  cv::Mat back = m.to_fisheye(eq);
  double err = 0;
  int n = 0;
  for (int j = 0; j < 400; ++j)
    for (int i = 0; i < 400; ++i) {
      double r = std::hypot(i + 0.5 - 200, j + 0.5 - 200);
      if (r < 190) {
        cv::Vec3b a = img.at<cv::Vec3b>(j, i), b = back.at<cv::Vec3b>(j, i);
        for (int c = 0; c < 3; ++c) err += std::abs(int(a[c]) - int(b[c]));
        n += 3;
      } else if (r > 201) {
        CHECK(back.at<cv::Vec3b>(j, i) == cv::Vec3b(0, 0, 0));
      }
    }
  CHECK(err / n < 2.0);
  // A narrower polar range leaves the outer ring empty.
  EquirectMapper inner(cam, {720, 180, 0.0, kThetaMax / 2});
  cv::Mat in_back = inner.to_fisheye(inner.to_equirect(img));
  CHECK(in_back.at<cv::Vec3b>(200, 390) == cv::Vec3b(0, 0, 0));
  CHECK(in_back.at<cv::Vec3b>(200, 250) != cv::Vec3b(0, 0, 0));
}
