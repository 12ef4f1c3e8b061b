#include "omnidist/eval/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"

namespace omnidist::eval {

std::vector<double> nice_ticks(double lo, double hi, int target) {
  if (!(hi > lo)) return {lo};
  const double raw = (hi - lo) / std::max(target, 1);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (raw <= m * mag) {
      step = m * mag;
      break;
    }
  std::vector<double> t;
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + step * 1e-9; v += step)
    t.push_back(std::fabs(v) < step * 1e-9 ? 0.0 : v);
  return t;
}

cv::Scalar palette_color(int i) {
  static const cv::Scalar c[] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44},  {40, 39, 214},
                                 {189, 103, 148}, {75, 86, 140}, {194, 119, 227}, {127, 127, 127},
                                 {34, 189, 188},  {207, 190, 23}};
  return c[((i % 10) + 10) % 10];
}

namespace {

std::string tick_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", std::fabs(v) < 1e-12 ? 0.0 : v);
  return buf;
}

void range_of(const std::vector<PlotSeries>& s, bool xaxis, double& lo, double& hi) {
  double a = INFINITY, b = -INFINITY;
  for (const auto& p : s)
    for (size_t i = 0; i < p.x.size() && i < p.y.size(); ++i) {
      if (!std::isfinite(p.x[i]) || !std::isfinite(p.y[i])) continue;
      const double v = xaxis ? p.x[i] : p.y[i];
      a = std::min(a, v);
      b = std::max(b, v);
      if (p.kind == PlotKind::Bar && !xaxis) a = std::min(a, 0.0);
    }
  if (!std::isfinite(a)) a = 0, b = 1;
  if (std::isnan(lo)) lo = a;
  if (std::isnan(hi)) hi = b;
  if (!(hi > lo)) {
    const double pad = std::fabs(lo) > 0 ? std::fabs(lo) * 0.1 : 1.0;
    lo -= pad;
    hi += pad;
  }
}

}  // namespace

cv::Mat render_plot(const std::vector<PlotSeries>& series, const PlotOptions& opt) {
  OD_CHECK(opt.width >= 200 && opt.height >= 150, "render_plot: image too small");
  cv::Mat img(opt.height, opt.width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  const int left = 80, right = 20, top = opt.title.empty() ? 20 : 45, bottom = 60;
  const cv::Rect area(left, top, opt.width - left - right, opt.height - top - bottom);

  double x0 = opt.x_min, x1 = opt.x_max, y0 = opt.y_min, y1 = opt.y_max;
  if (!opt.x_labels.empty()) {
    if (std::isnan(x0)) x0 = -0.5;
    if (std::isnan(x1)) x1 = opt.x_labels.size() - 0.5;
  }
  range_of(series, true, x0, x1);
  range_of(series, false, y0, y1);
  if (std::isnan(opt.y_max)) y1 += (y1 - y0) * 0.05;  // headroom for automatic ranges
  auto px = [&](double x) { return area.x + (x - x0) / (x1 - x0) * area.width; };
  auto py = [&](double y) { return area.y + area.height - (y - y0) / (y1 - y0) * area.height; };
  auto pt = [&](double x, double y) { return cv::Point(cvRound(px(x)), cvRound(py(y))); };

  // Grid, ticks and tick labels.
  const cv::Scalar grid(230, 230, 230), axis(0, 0, 0), text(40, 40, 40);
  std::vector<std::pair<double, std::string>> xt;
  if (!opt.x_labels.empty())
    for (size_t i = 0; i < opt.x_labels.size(); ++i) xt.emplace_back(double(i), opt.x_labels[i]);
  else
    for (double v : nice_ticks(x0, x1)) xt.emplace_back(v, tick_text(v));
  for (const auto& [v, s] : xt) {
    if (v < x0 || v > x1) continue;
    const int X = cvRound(px(v));
    cv::line(img, {X, area.y}, {X, area.y + area.height}, grid, 1);
    cv::line(img, {X, area.y + area.height}, {X, area.y + area.height + 5}, axis, 1);
    int base = 0;
    auto sz = cv::getTextSize(s, font, 0.4, 1, &base);
    cv::putText(img, s, {X - sz.width / 2, area.y + area.height + 20}, font, 0.4, text, 1, cv::LINE_AA);
  }
  for (double v : nice_ticks(y0, y1)) {
    if (v < y0 || v > y1) continue;
    const int Y = cvRound(py(v));
    cv::line(img, {area.x, Y}, {area.x + area.width, Y}, grid, 1);
    cv::line(img, {area.x - 5, Y}, {area.x, Y}, axis, 1);
    int base = 0;
    const std::string s = tick_text(v);
    auto sz = cv::getTextSize(s, font, 0.4, 1, &base);
    cv::putText(img, s, {area.x - 8 - sz.width, Y + sz.height / 2}, font, 0.4, text, 1, cv::LINE_AA);
  }

  if (opt.identity_line) {
    const double a = std::max(x0, y0), b = std::min(x1, y1);
    for (double t = a; t < b; t += (b - a) / 40) {
      const double u = std::min(t + (b - a) / 80, b);
      cv::line(img, pt(t, t), pt(u, u), cv::Scalar(120, 120, 120), 1, cv::LINE_AA);
    }
  }

  // Data, clipped to the plot area.
  cv::Mat roi = img(area);
  const cv::Point off(-area.x, -area.y);
  int nbars = 0, bar_index = 0;
  for (const auto& s : series) nbars += s.kind == PlotKind::Bar;
  for (size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    const cv::Scalar col = s.color[0] < 0 ? palette_color(static_cast<int>(k)) : s.color;
    const size_t n = std::min(s.x.size(), s.y.size());
    if (s.kind == PlotKind::Line) {
      std::vector<cv::Point> run;
      auto flush = [&] {
        if (run.size() >= 2) cv::polylines(roi, run, false, col, s.thickness, cv::LINE_AA);
        run.clear();
      };
      for (size_t i = 0; i < n; ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
          flush();
          continue;
        }
        run.push_back(pt(s.x[i], s.y[i]) + off);
      }
      flush();
    } else if (s.kind == PlotKind::Scatter) {
      for (size_t i = 0; i < n; ++i)
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i]))
          cv::circle(roi, pt(s.x[i], s.y[i]) + off, std::max(1, s.thickness), col, -1, cv::LINE_AA);
    } else {
      const double slot = 0.8 / std::max(nbars, 1);
      for (size_t i = 0; i < n; ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
        const double a = s.x[i] - 0.4 + slot * bar_index, b = a + slot;
        cv::rectangle(roi, cv::Point(pt(a, std::max(y0, 0.0))) + off, cv::Point(pt(b, s.y[i])) + off, col,
                      -1);
      }
      ++bar_index;
    }
  }
  cv::rectangle(img, area, axis, 1);

  // Labels, title, legend.
  int base = 0;
  if (!opt.title.empty()) {
    auto sz = cv::getTextSize(opt.title, font, 0.6, 1, &base);
    cv::putText(img, opt.title, {(opt.width - sz.width) / 2, 28}, font, 0.6, axis, 1, cv::LINE_AA);
  }
  if (!opt.xlabel.empty()) {
    auto sz = cv::getTextSize(opt.xlabel, font, 0.5, 1, &base);
    cv::putText(img, opt.xlabel, {area.x + (area.width - sz.width) / 2, opt.height - 15}, font, 0.5, axis, 1,
                cv::LINE_AA);
  }
  if (!opt.ylabel.empty()) {
    // Vertical text: draw horizontally, then rotate into place.
    auto sz = cv::getTextSize(opt.ylabel, font, 0.5, 1, &base);
    cv::Mat t(sz.height + base + 4, sz.width + 4, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::putText(t, opt.ylabel, {2, sz.height + 2}, font, 0.5, axis, 1, cv::LINE_AA);
    cv::Mat r;
    cv::rotate(t, r, cv::ROTATE_90_COUNTERCLOCKWISE);
    const int y = std::max(0, area.y + (area.height - r.rows) / 2);
    if (y + r.rows <= img.rows && 8 + r.cols <= img.cols) r.copyTo(img(cv::Rect(8, y, r.cols, r.rows)));
  }
  int ly = area.y + 18;
  for (size_t k = 0; k < series.size(); ++k) {
    if (series[k].label.empty()) continue;
    const cv::Scalar col = series[k].color[0] < 0 ? palette_color(static_cast<int>(k)) : series[k].color;
    auto sz = cv::getTextSize(series[k].label, font, 0.45, 1, &base);
    const int lx = area.x + area.width - sz.width - 40;
    cv::rectangle(img, {lx, ly - 10}, {lx + 18, ly}, col, -1);
    cv::putText(img, series[k].label, {lx + 24, ly}, font, 0.45, text, 1, cv::LINE_AA);
    ly += 20;
  }
  return img;
}

void save_png(const std::string& path, const cv::Mat& image) {
  std::vector<uchar> buf;
  OD_CHECK(cv::imencode(".png", image, buf), "could not encode PNG for ", path);
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) make_dirs(parent.string());
  write_file_atomic(path, std::string(buf.begin(), buf.end()));
}

}  // namespace omnidist::eval
