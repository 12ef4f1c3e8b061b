#include "omnidist/data/transforms.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "omnidist/core/config.hpp"
#include "omnidist/data/labels.hpp"

namespace omnidist::data {
namespace {

constexpr double kPi = 3.14159265358979323846;

cv::Point2f apply(const cv::Matx33d& M, cv::Point2f p) {
  double x = M(0, 0) * p.x + M(0, 1) * p.y + M(0, 2);
  double y = M(1, 0) * p.x + M(1, 1) * p.y + M(1, 2);
  double w = M(2, 0) * p.x + M(2, 1) * p.y + M(2, 2);
  return {float(x / w), float(y / w)};
}

cv::Matx33d translation(double tx, double ty) { return {1, 0, tx, 0, 1, ty, 0, 0, 1}; }

bool near(double a, double b) { return std::fabs(a - b) < 1e-9; }

// Which cv::flip code M is (continuous coordinates), or -2 for identity, 99 for neither.
int flip_code(const cv::Matx33d& M, cv::Size sz) {
  if (!near(M(2, 0), 0) || !near(M(2, 1), 0) || !near(M(2, 2), 1)) return 99;
  if (!near(M(0, 1), 0) || !near(M(1, 0), 0)) return 99;
  bool lr = near(M(0, 0), -1) && near(M(0, 2), sz.width);
  bool ud = near(M(1, 1), -1) && near(M(1, 2), sz.height);
  bool x_id = near(M(0, 0), 1) && near(M(0, 2), 0);
  bool y_id = near(M(1, 1), 1) && near(M(1, 2), 0);
  if (x_id && y_id) return -2;
  if (lr && y_id) return 1;
  if (x_id && ud) return 0;
  if (lr && ud) return -1;
  return 99;
}

}  // namespace

TransformOptions TransformOptions::none() {
  TransformOptions o;
  o.fliplr = 0;
  o.hsv_h = o.hsv_s = o.hsv_v = 0;
  return o;
}

TransformOptions TransformOptions::from_config(const Config& cfg, const std::string& sec) {
  TransformOptions o;
  auto rd = [&](const char* key, float& v) {
    std::string k = sec.empty() ? key : sec + "." + key;
    if (cfg.has(k)) v = cfg.get<float>(k);
  };
  rd("rotate", o.rotate);
  rd("fliplr", o.fliplr);
  rd("flipud", o.flipud);
  rd("hsv_h", o.hsv_h);
  rd("hsv_s", o.hsv_s);
  rd("hsv_v", o.hsv_v);
  rd("degrees", o.degrees);
  rd("translate", o.translate);
  rd("scale", o.scale);
  rd("shear", o.shear);
  rd("perspective", o.perspective);
  rd("mosaic", o.mosaic);
  rd("roll", o.roll);
  return o;
}

bool TransformOptions::any_geometric() const {
  return rotate != 0 || fliplr > 0 || flipud > 0 || degrees != 0 || translate != 0 ||
         scale != 0 || shear != 0 || perspective != 0 || roll > 0;
}

cv::Matx33d rotation_about(cv::Point2f c, double deg) {
  double a = deg * kPi / 180, ca = std::cos(a), sa = std::sin(a);
  // y points down, so this is a counter-clockwise turn on screen (as OpenCV's).
  cv::Matx33d R(ca, sa, 0, -sa, ca, 0, 0, 0, 1);
  return translation(c.x, c.y) * R * translation(-c.x, -c.y);
}

cv::Matx33d flip_about(cv::Point2f c, bool lr, bool ud) {
  cv::Matx33d F(lr ? -1 : 1, 0, 0, 0, ud ? -1 : 1, 0, 0, 0, 1);
  return translation(c.x, c.y) * F * translation(-c.x, -c.y);
}

cv::Matx33d random_perspective_matrix(cv::Point2f c, cv::Size size, const TransformOptions& o,
                                      Rng& rng) {
  // Always draw the same 7 numbers so later draws do not depend on options.
  double px = rng.uniform(-1, 1), py = rng.uniform(-1, 1), ang = rng.uniform(-1, 1),
         sc = rng.uniform(-1, 1), shx = rng.uniform(-1, 1), shy = rng.uniform(-1, 1),
         tx = rng.uniform(-1, 1), ty = rng.uniform(-1, 1);
  cv::Matx33d C = translation(-c.x, -c.y);
  cv::Matx33d P = cv::Matx33d::eye();
  P(2, 0) = px * o.perspective;
  P(2, 1) = py * o.perspective;
  double a = ang * o.degrees * kPi / 180, s = 1 + sc * o.scale;
  cv::Matx33d R(s * std::cos(a), s * std::sin(a), 0, -s * std::sin(a), s * std::cos(a), 0, 0, 0,
                1);
  cv::Matx33d S = cv::Matx33d::eye();
  S(0, 1) = std::tan(shx * o.shear * kPi / 180);
  S(1, 0) = std::tan(shy * o.shear * kPi / 180);
  cv::Matx33d T = translation(c.x + tx * o.translate * size.width,
                              c.y + ty * o.translate * size.height);
  return T * S * R * P * C;
}

bool clip_and_filter(cv::Rect2f& b, cv::Size size, const TransformOptions& o) {
  float area0 = b.width * b.height;
  float x0 = std::max(0.f, b.x), y0 = std::max(0.f, b.y);
  float x1 = std::min(float(size.width), b.x + b.width);
  float y1 = std::min(float(size.height), b.y + b.height);
  float w = x1 - x0, h = y1 - y0;
  if (w < o.min_size || h < o.min_size) return false;
  if (area0 > 0 && w * h / area0 < o.min_area_ratio) return false;
  if (std::max(w / h, h / w) > o.max_aspect) return false;
  b = cv::Rect2f(x0, y0, w, h);
  return true;
}

void warp_sample(Sample& s, const cv::Matx33d& M, const TransformOptions& o) {
  const cv::Size sz = s.image.size();
  int code = flip_code(M, sz);
  if (code == -2) return;
  cv::Mat out;
  if (code != 99) {
    cv::flip(s.image, out, code);
  } else {
    // OpenCV indexes pixel centres at integers: M_cv = T(-0.5)·M·T(0.5).
    cv::Matx33d Mc = translation(-0.5, -0.5) * M * translation(0.5, 0.5);
    const cv::Scalar fill = cv::Scalar::all(o.fill);
    if (near(M(2, 0), 0) && near(M(2, 1), 0)) {
      cv::Matx23d A(Mc(0, 0), Mc(0, 1), Mc(0, 2), Mc(1, 0), Mc(1, 1), Mc(1, 2));
      cv::warpAffine(s.image, out, A, sz, cv::INTER_LINEAR, cv::BORDER_CONSTANT, fill);
    } else {
      cv::warpPerspective(s.image, out, Mc, sz, cv::INTER_LINEAR, cv::BORDER_CONSTANT, fill);
    }
  }
  s.image = out;
  std::vector<Object> kept;
  kept.reserve(s.objects.size());
  for (auto& ob : s.objects) {
    std::vector<cv::Point2f> pts;
    if (!ob.polygon.empty()) {
      for (auto& p : ob.polygon) p = apply(M, p);
      pts = ob.polygon;
    } else {
      const auto& b = ob.box;
      pts = {apply(M, {b.x, b.y}), apply(M, {b.x + b.width, b.y}),
             apply(M, {b.x + b.width, b.y + b.height}), apply(M, {b.x, b.y + b.height})};
    }
    ob.box = polygon_bounds(pts);
    if (!clip_and_filter(ob.box, sz, o)) continue;
    for (auto& p : ob.polygon) {
      p.x = std::clamp(p.x, 0.f, float(sz.width));
      p.y = std::clamp(p.y, 0.f, float(sz.height));
    }
    kept.push_back(std::move(ob));
  }
  s.objects = std::move(kept);
}

void roll_sample(Sample& s, int shift, const TransformOptions& o) {
  const int W = s.image.cols;
  if (W == 0) return;
  shift = ((shift % W) + W) % W;
  if (shift == 0) return;
  cv::Mat out(s.image.size(), s.image.type());
  s.image.colRange(0, W - shift).copyTo(out.colRange(shift, W));
  s.image.colRange(W - shift, W).copyTo(out.colRange(0, shift));
  s.image = out;

  // Join pairs split at the old seam: one piece touching x = W, one touching
  // x = 0, same class and distance, overlapping rows.
  std::vector<Object> objs = std::move(s.objects);
  std::vector<bool> used(objs.size(), false);
  std::vector<Object> whole;
  const float edge = 0.5f;
  for (size_t i = 0; i < objs.size(); ++i) {
    if (used[i]) continue;
    Object a = objs[i];
    if (a.box.x + a.box.width >= W - edge) {
      for (size_t j = 0; j < objs.size(); ++j) {
        if (j == i || used[j]) continue;
        const auto& b = objs[j];
        if (b.box.x > edge || b.cls != a.cls || b.distance != a.distance) continue;
        float top = std::max(a.box.y, b.box.y);
        float bot = std::min(a.box.y + a.box.height, b.box.y + b.box.height);
        float uni = std::max(a.box.y + a.box.height, b.box.y + b.box.height) -
                    std::min(a.box.y, b.box.y);
        if (uni <= 0 || (bot - top) / uni < 0.5f) continue;
        float y0 = std::min(a.box.y, b.box.y);
        a.box = cv::Rect2f(a.box.x, y0, (W - a.box.x) + (b.box.x + b.box.width), uni);
        a.polygon.clear();
        used[j] = true;
        break;
      }
    }
    used[i] = true;
    whole.push_back(std::move(a));
  }
  // Shift, then split what crosses the new seam.
  std::vector<Object> kept;
  for (auto& ob : whole) {
    float x0 = std::fmod(ob.box.x + shift, float(W));
    float x1 = x0 + ob.box.width;
    if (x1 <= W + 1e-3f) {
      const float delta = x0 - ob.box.x;
      ob.box.x = x0;
      ob.box.width = std::min(ob.box.width, W - x0);
      for (auto& p : ob.polygon) p.x = std::clamp(p.x + delta, 0.f, float(W));
      kept.push_back(std::move(ob));
      continue;
    }
    float area = ob.box.width * ob.box.height;
    for (auto piece : {cv::Rect2f(x0, ob.box.y, W - x0, ob.box.height),
                       cv::Rect2f(0, ob.box.y, x1 - W, ob.box.height)}) {
      if (piece.width < o.min_size || piece.height < o.min_size) continue;
      if (area > 0 && piece.area() / area < o.min_area_ratio) continue;
      Object p = ob;
      p.box = piece;
      p.polygon.clear();
      kept.push_back(std::move(p));
    }
  }
  s.objects = std::move(kept);
}

void hsv_jitter(cv::Mat& bgr, float hg, float sg, float vg, Rng& rng) {
  double r0 = rng.uniform(-1, 1) * hg + 1, r1 = rng.uniform(-1, 1) * sg + 1,
         r2 = rng.uniform(-1, 1) * vg + 1;
  if (hg == 0 && sg == 0 && vg == 0) return;
  // YOLOv7's LUTs: hue wraps at 180, saturation and value clip; truncation as numpy's astype.
  cv::Mat lut(1, 256, CV_8UC3);
  for (int x = 0; x < 256; ++x) {
    lut.at<cv::Vec3b>(0, x) =
        cv::Vec3b(uchar(int(x * r0) % 180), uchar(std::clamp(std::floor(x * r1), 0.0, 255.0)),
                  uchar(std::clamp(std::floor(x * r2), 0.0, 255.0)));
  }
  cv::Mat hsv;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  cv::LUT(hsv, lut, hsv);
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
}

void augment(Sample& s, cv::Point2f pp, bool equirect, const TransformOptions& o, Rng& rng) {
  // Fixed draw order: rotation, flips, roll, perspective (7), hsv (3).
  double rot = rng.uniform(-1, 1) * o.rotate;
  bool lr = rng.bernoulli(o.fliplr), ud = rng.bernoulli(o.flipud);
  bool do_roll = rng.bernoulli(o.roll);
  double roll_u = rng.uniform();
  const cv::Size sz = s.image.size();
  if (equirect) {
    int shift = int(std::lround(rot / 360.0 * sz.width));
    if (do_roll) shift += int(roll_u * sz.width);
    roll_sample(s, shift, o);
    cv::Matx33d M = random_perspective_matrix({sz.width / 2.f, sz.height / 2.f}, sz, o, rng);
    if (lr) M = flip_about({sz.width / 2.f, sz.height / 2.f}, true, false) * M;
    warp_sample(s, M, o);
  } else {
    cv::Matx33d M = random_perspective_matrix(pp, sz, o, rng) * flip_about(pp, lr, ud) *
                    rotation_about(pp, rot);
    warp_sample(s, M, o);
  }
  if (s.image.type() == CV_8UC3) hsv_jitter(s.image, o.hsv_h, o.hsv_s, o.hsv_v, rng);
}

}  // namespace omnidist::data
