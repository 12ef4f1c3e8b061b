#include "omnidist/geometry/equirect.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "omnidist/core/error.hpp"

namespace omnidist::geometry {
namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2 * kPi;

double wrap_2pi(double a) {
  a = std::fmod(a, kTwoPi);
  if (a < 0) a += kTwoPi;
  if (a >= kTwoPi) a = 0;
  return a;
}
}  // namespace

std::vector<PixelBox> split_at_seam(const EquirectBox& b, int width) {
  if (b.x2 <= width) return {PixelBox{b.x1, b.y1, b.x2, b.y2}};
  std::vector<PixelBox> out{PixelBox{b.x1, b.y1, double(width), b.y2}};
  out.push_back(PixelBox{0.0, b.y1, std::min(b.x2 - width, double(width)), b.y2});
  return out;
}

EquirectMapper::EquirectMapper(const Camera& cam, EquirectOptions opt) : cam_(cam), opt_(opt) {
  OD_CHECK(opt_.width > 0 && opt_.height > 0, "equirect size must be positive, got ", opt_.width,
           "x", opt_.height);
  if (opt_.theta_max <= 0) opt_.theta_max = cam_.lens().max_theta();
  OD_CHECK(opt_.theta_min >= 0 && opt_.theta_min < opt_.theta_max,
           "equirect theta range must satisfy 0 <= theta_min < theta_max, got [", opt_.theta_min,
           ", ", opt_.theta_max, "]");
}

double EquirectMapper::theta_of_row(double v) const {
  return opt_.theta_min + (opt_.theta_max - opt_.theta_min) * v / opt_.height;
}
double EquirectMapper::row_of_theta(double t) const {
  return (t - opt_.theta_min) / (opt_.theta_max - opt_.theta_min) * opt_.height;
}

std::optional<cv::Point2d> EquirectMapper::fisheye_to_equirect(const cv::Point2d& p) const {
  double dx = p.x - cam_.cx(), dy = p.y - cam_.cy();
  double t = cam_.lens().theta(std::hypot(dx, dy));
  if (!std::isfinite(t)) return std::nullopt;
  double phi = wrap_2pi(std::atan2(dy, dx));
  return cv::Point2d(phi / kTwoPi * opt_.width, row_of_theta(t));
}

std::optional<cv::Point2d> EquirectMapper::equirect_to_fisheye(const cv::Point2d& q) const {
  double t = theta_of_row(q.y);
  double r = cam_.lens().radius(t);
  if (!std::isfinite(r)) return std::nullopt;
  double phi = kTwoPi * q.x / opt_.width;
  return cv::Point2d(cam_.cx() + r * std::cos(phi), cam_.cy() + r * std::sin(phi));
}

std::pair<cv::Mat, cv::Mat> EquirectMapper::equirect_maps() const {
  const int W = opt_.width, H = opt_.height;
  cv::Mat mx(H, W, CV_32FC1), my(H, W, CV_32FC1);
  std::vector<double> c(W), s(W);
  for (int i = 0; i < W; ++i) {
    double phi = kTwoPi * (i + 0.5) / W;
    c[i] = std::cos(phi);
    s[i] = std::sin(phi);
  }
  for (int j = 0; j < H; ++j) {
    double r = cam_.lens().radius(theta_of_row(j + 0.5));
    float* px = mx.ptr<float>(j);
    float* py = my.ptr<float>(j);
    for (int i = 0; i < W; ++i) {
      if (!std::isfinite(r)) {
        px[i] = py[i] = -1.f;
      } else {  // centre coordinates: subtract half a pixel
        px[i] = float(cam_.cx() + r * c[i] - 0.5);
        py[i] = float(cam_.cy() + r * s[i] - 0.5);
      }
    }
  }
  return {mx, my};
}

std::pair<cv::Mat, cv::Mat> EquirectMapper::fisheye_maps() const {
  const int W = cam_.width(), H = cam_.height();
  cv::Mat mx(H, W, CV_32FC1), my(H, W, CV_32FC1);
  for (int j = 0; j < H; ++j) {
    float* px = mx.ptr<float>(j);
    float* py = my.ptr<float>(j);
    for (int i = 0; i < W; ++i) {
      auto q = fisheye_to_equirect({i + 0.5, j + 0.5});
      if (!q || q->y < 0 || q->y > opt_.height) {
        px[i] = py[i] = -1.f;
      } else {  // +1: the padded image has one wrapped column on the left
        px[i] = float(q->x - 0.5 + 1.0);
        py[i] = float(q->y - 0.5);
      }
    }
  }
  return {mx, my};
}

cv::Mat EquirectMapper::pad_seam(const cv::Mat& eq) {
  OD_CHECK(!eq.empty(), "pad_seam: empty image");
  cv::Mat out;
  cv::hconcat(std::vector<cv::Mat>{eq.col(eq.cols - 1), eq, eq.col(0)}, out);
  return out;
}

cv::Mat EquirectMapper::to_equirect(const cv::Mat& fisheye, int interpolation) const {
  OD_CHECK(fisheye.cols == cam_.width() && fisheye.rows == cam_.height(),
           "to_equirect: image is ", fisheye.cols, "x", fisheye.rows, ", camera expects ",
           cam_.width(), "x", cam_.height());
  auto [mx, my] = equirect_maps();
  cv::Mat out;
  cv::remap(fisheye, out, mx, my, interpolation, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  return out;
}

cv::Mat EquirectMapper::to_fisheye(const cv::Mat& eq, int interpolation) const {
  OD_CHECK(eq.cols == opt_.width && eq.rows == opt_.height, "to_fisheye: image is ", eq.cols, "x",
           eq.rows, ", mapper expects ", opt_.width, "x", opt_.height);
  auto [mx, my] = fisheye_maps();
  cv::Mat out;
  cv::remap(pad_seam(eq), out, mx, my, interpolation, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  return out;
}

EquirectBox EquirectMapper::box_to_equirect(const PixelBox& in, int n) const {
  n = std::max(n, 1);
  PixelBox b{std::min(in.x1, in.x2), std::min(in.y1, in.y2), std::max(in.x1, in.x2),
             std::max(in.y1, in.y2)};
  const double cx = cam_.cx(), cy = cam_.cy();
  const double rmax = cam_.lens().max_radius();
  // Boundary samples plus the exact extremes: the corners (azimuth and far
  // radius) and the point nearest the principal point (near radius).
  std::vector<cv::Point2d> pts;
  for (int k = 0; k < n; ++k) {
    double a = double(k) / n;
    pts.emplace_back(b.x1 + a * b.width(), b.y1);
    pts.emplace_back(b.x2, b.y1 + a * b.height());
    pts.emplace_back(b.x2 - a * b.width(), b.y2);
    pts.emplace_back(b.x1, b.y2 - a * b.height());
  }
  cv::Point2d foot(std::clamp(cx, b.x1, b.x2), std::clamp(cy, b.y1, b.y2));
  pts.push_back(foot);

  double tmin = std::numeric_limits<double>::infinity(), tmax = -tmin;
  std::vector<double> phis;
  phis.reserve(pts.size());
  for (auto& p : pts) {
    double dx = p.x - cx, dy = p.y - cy;
    double r = std::min(std::hypot(dx, dy), rmax);  // parts beyond the lens clip to its rim
    double t = cam_.lens().theta(r);
    tmin = std::min(tmin, t);
    tmax = std::max(tmax, t);
    if (dx != 0 || dy != 0) phis.push_back(wrap_2pi(std::atan2(dy, dx)));
  }
  EquirectBox out;
  out.y1 = std::clamp(row_of_theta(tmin), 0.0, double(opt_.height));
  out.y2 = std::clamp(row_of_theta(tmax), 0.0, double(opt_.height));
  const double W = opt_.width;
  if (b.contains(cx, cy) || phis.empty()) {
    out.x1 = 0;
    out.x2 = W;
    return out;
  }
  // Minimal covering arc = the circle minus the largest gap between azimuths.
  std::sort(phis.begin(), phis.end());
  double best_gap = phis.front() + kTwoPi - phis.back();
  size_t best = phis.size() - 1;  // gap after index `best`
  for (size_t i = 0; i + 1 < phis.size(); ++i) {
    double g = phis[i + 1] - phis[i];
    if (g > best_gap) {
      best_gap = g;
      best = i;
    }
  }
  double start = phis[(best + 1) % phis.size()];
  double arc = kTwoPi - best_gap;
  out.x1 = start / kTwoPi * W;
  if (out.x1 >= W) out.x1 = 0;
  out.x2 = out.x1 + arc / kTwoPi * W;
  return out;
}

PixelBox EquirectMapper::box_to_fisheye(const EquirectBox& b, int n) const {
  n = std::max(n, 1);
  const double tmax_lens = cam_.lens().max_theta();
  // Rows whose θ lies beyond the lens are clamped to its rim.
  auto clamp_row = [&](double v) {
    double vmax = row_of_theta(tmax_lens);
    return std::clamp(v, row_of_theta(0.0), vmax);
  };
  double y1 = clamp_row(std::min(b.y1, b.y2)), y2 = clamp_row(std::max(b.y1, b.y2));
  double x1 = b.x1, x2 = std::max(b.x1, b.x2);
  std::vector<cv::Point2d> q;
  for (int k = 0; k <= n; ++k) {
    double a = double(k) / n;
    double u = x1 + a * (x2 - x1), v = y1 + a * (y2 - y1);
    q.emplace_back(u, y1);
    q.emplace_back(u, y2);
    q.emplace_back(x1, v);
    q.emplace_back(x2, v);
  }
  // Arc extremes in x or y lie where the azimuth is a multiple of π/2.
  const double W = opt_.width;
  for (int k = int(std::floor(4 * x1 / W)); k <= int(std::ceil(4 * x2 / W)); ++k) {
    double u = k * W / 4;
    if (u >= x1 && u <= x2) {
      q.emplace_back(u, y1);
      q.emplace_back(u, y2);
    }
  }
  PixelBox out{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
               -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  for (auto& p : q) {
    auto f = equirect_to_fisheye(p);
    if (!f) continue;
    out.x1 = std::min(out.x1, f->x);
    out.y1 = std::min(out.y1, f->y);
    out.x2 = std::max(out.x2, f->x);
    out.y2 = std::max(out.y2, f->y);
  }
  OD_CHECK(std::isfinite(out.x1), "box_to_fisheye: box lies outside the lens' range");
  return out;
}

}  // namespace omnidist::geometry
