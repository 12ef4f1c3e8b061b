#include "omnidist/eval/plot.hpp"

#include <fmt/format.h>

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
  return fmt::format("{:g}", std::fabs(v) < 1e-12 ? 0.0 : v);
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
  const bool fixed_lo = !std::isnan(lo), fixed_hi = !std::isnan(hi);
  if (!fixed_lo) lo = a;
  if (!fixed_hi) hi = b;
  if (!(hi > lo)) {  // flat data: widen the free side(s) only (a fixed 0 stays the floor)
    const double pad = std::fabs(lo) > 0 ? std::fabs(lo) * 0.1 : 1.0;
    if (!fixed_lo) lo -= pad;
    if (!fixed_hi) hi += pad;
    if (!(hi > lo)) hi = lo + 2 * pad;
  }
}

// Height in pixels of the legend box render_plot draws (0 without labels).
int legend_height(const std::vector<PlotSeries>& series, int /*font*/, double fs) {
  int n = 0;
  for (const auto& p : series) n += !p.label.empty();
  return n > 0 ? n * int(22 * fs) + 8 : 0;
}

const cv::Scalar kGridColor(230, 230, 230), kAxisColor(0, 0, 0), kTextColor(40, 40, 40);

// The plot area and the data ranges it shows, with the data-to-pixel mapping.
struct PlotFrame {
  cv::Rect area;
  double x0 = 0, x1 = 0, y0 = 0, y1 = 0;
  double px(double x) const { return area.x + (x - x0) / (x1 - x0) * area.width; }
  double py(double y) const { return area.y + area.height - (y - y0) / (y1 - y0) * area.height; }
  cv::Point pt(double x, double y) const { return cv::Point(cvRound(px(x)), cvRound(py(y))); }
};

// Data ranges: the fixed ones from `opt`, the automatic ones from the data
// with some room around it.
PlotFrame plot_frame(const std::vector<PlotSeries>& series, const PlotOptions& opt, const cv::Rect& area, int font,
                     double fs) {
  PlotFrame f;
  f.area = area;
  double &x0 = f.x0, &x1 = f.x1, &y0 = f.y0, &y1 = f.y1;
  x0 = opt.x_min, x1 = opt.x_max, y0 = opt.y_min, y1 = opt.y_max;
  if (!opt.x_labels.empty()) {
    if (std::isnan(x0)) x0 = -0.5;
    if (std::isnan(x1)) x1 = opt.x_labels.size() - 0.5;
  }
  range_of(series, true, x0, x1);
  range_of(series, false, y0, y1);
  // Automatic ranges get 5% room, so low and high series stay off the frame.
  const double span = y1 - y0;
  if (std::isnan(opt.y_max)) y1 += span * 0.05;
  bool bars = false;  // bars grow from 0: no room below
  for (const auto& p : series) bars |= p.kind == PlotKind::Bar;
  if (std::isnan(opt.y_min) && !bars) y0 -= span * 0.05;
  // Automatic x ranges too: the first and last point (epoch) sit off the frame.
  const double xspan = x1 - x0;
  if (opt.x_labels.empty() && std::isnan(opt.x_min)) x0 -= xspan * 0.04;
  if (opt.x_labels.empty() && std::isnan(opt.x_max)) x1 += xspan * 0.04;
  // The legend sits top-right inside the plot: an automatic range of bars
  // gets the headroom that keeps the tallest bar below it.
  const int legend_h = legend_height(series, font, fs);
  const double free = area.height - (legend_h + 16);
  if (bars && std::isnan(opt.y_max) && legend_h > 0 && free > 0.3 * area.height)
    y1 = y0 + (y1 - y0) * area.height / free;
  return f;
}

// Grid, ticks and tick labels.
void draw_ticks(cv::Mat& img, const PlotFrame& f, const PlotOptions& opt, int font, double fs) {
  const cv::Rect& area = f.area;
  std::vector<std::pair<double, std::string>> xt;
  if (!opt.x_labels.empty())
    for (size_t i = 0; i < opt.x_labels.size(); ++i) xt.emplace_back(double(i), opt.x_labels[i]);
  else
    for (double v : nice_ticks(f.x0, f.x1))
      if (!opt.integer_x || std::fabs(v - std::round(v)) < 1e-9) xt.emplace_back(v, tick_text(v));
  if (opt.integer_x && xt.empty())
    for (double v = std::ceil(f.x0); v <= f.x1; v += 1) xt.emplace_back(v, tick_text(v));
  for (const auto& [v, s] : xt) {
    if (v < f.x0 || v > f.x1) continue;
    const int X = cvRound(f.px(v));
    cv::line(img, {X, area.y}, {X, area.y + area.height}, kGridColor, 1);
    cv::line(img, {X, area.y + area.height}, {X, area.y + area.height + 5}, kAxisColor, 1);
    int base = 0;
    auto sz = cv::getTextSize(s, font, 0.5 * fs, 1, &base);
    cv::putText(img, s, {X - sz.width / 2, area.y + area.height + int(24 * fs)}, font, 0.5 * fs, kTextColor, 1,
                cv::LINE_AA);
  }
  for (double v : nice_ticks(f.y0, f.y1)) {
    if (v < f.y0 || v > f.y1) continue;
    const int Y = cvRound(f.py(v));
    cv::line(img, {area.x, Y}, {area.x + area.width, Y}, kGridColor, 1);
    cv::line(img, {area.x - 5, Y}, {area.x, Y}, kAxisColor, 1);
    int base = 0;
    const std::string s = tick_text(v);
    auto sz = cv::getTextSize(s, font, 0.5 * fs, 1, &base);
    cv::putText(img, s, {area.x - 8 - sz.width, Y + sz.height / 2}, font, 0.5 * fs, kTextColor, 1, cv::LINE_AA);
  }
}

// Dashed y = x over the range both axes share.
void draw_identity_line(cv::Mat& img, const PlotFrame& f) {
  const double a = std::max(f.x0, f.y0), b = std::min(f.x1, f.y1);
  for (double t = a; t < b; t += (b - a) / 40) {
    const double u = std::min(t + (b - a) / 80, b);
    cv::line(img, f.pt(t, t), f.pt(u, u), cv::Scalar(120, 120, 120), 1, cv::LINE_AA);
  }
}

// A line series into `roi` (the plot area; `off` shifts image points into
// it), broken at non-finite points.
void draw_line_series(cv::Mat& roi, const PlotSeries& s, const cv::Scalar& col, const PlotFrame& f,
                      const cv::Point& off) {
  const size_t n = std::min(s.x.size(), s.y.size());
  std::vector<cv::Point> run;
  auto flush = [&] {
    if (run.size() >= 2) cv::polylines(roi, run, false, col, s.thickness, cv::LINE_AA);
    // A lone point (one epoch, or one between gaps) would vanish as a line: mark it.
    if (run.size() == 1) cv::circle(roi, run[0], s.thickness + 2, col, -1, cv::LINE_AA);
    run.clear();
  };
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
      flush();
      continue;
    }
    run.push_back(f.pt(s.x[i], s.y[i]) + off);
  }
  flush();
}

// Data, clipped to the plot area; bar series share each x slot side by side.
void draw_series(cv::Mat& img, const std::vector<PlotSeries>& series, const PlotFrame& f) {
  cv::Mat roi = img(f.area);
  const cv::Point off(-f.area.x, -f.area.y);
  int nbars = 0, bar_index = 0;
  for (const auto& s : series) nbars += s.kind == PlotKind::Bar;
  for (size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    const cv::Scalar col = s.color[0] < 0 ? palette_color(static_cast<int>(k)) : s.color;
    const size_t n = std::min(s.x.size(), s.y.size());
    if (s.kind == PlotKind::Line) {
      draw_line_series(roi, s, col, f, off);
    } else if (s.kind == PlotKind::Scatter) {
      for (size_t i = 0; i < n; ++i)
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i]))
          cv::circle(roi, f.pt(s.x[i], s.y[i]) + off, std::max(1, s.thickness), col, -1, cv::LINE_AA);
    } else {
      const double slot = 0.8 / std::max(nbars, 1);
      for (size_t i = 0; i < n; ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
        const double a = s.x[i] - 0.4 + slot * bar_index, b = a + slot;
        cv::rectangle(roi, cv::Point(f.pt(a, std::max(f.y0, 0.0))) + off, cv::Point(f.pt(b, s.y[i])) + off, col,
                      -1);
      }
      ++bar_index;
    }
  }
}

// Title and axis labels.
void draw_titles(cv::Mat& img, const PlotOptions& opt, const cv::Rect& area, int font, double fs) {
  int base = 0;
  if (!opt.title.empty()) {
    auto sz = cv::getTextSize(opt.title, font, 0.7 * fs, fs > 1.2 ? 2 : 1, &base);
    cv::putText(img, opt.title, {(opt.width - sz.width) / 2, int(32 * fs)}, font, 0.7 * fs, kAxisColor,
                fs > 1.2 ? 2 : 1, cv::LINE_AA);
  }
  if (!opt.xlabel.empty()) {
    auto sz = cv::getTextSize(opt.xlabel, font, 0.6 * fs, 1, &base);
    cv::putText(img, opt.xlabel, {area.x + (area.width - sz.width) / 2, opt.height - int(14 * fs)}, font, 0.6 * fs,
                kAxisColor, 1, cv::LINE_AA);
  }
  if (!opt.ylabel.empty()) {
    // Vertical text: draw horizontally, then rotate into place.
    auto sz = cv::getTextSize(opt.ylabel, font, 0.6 * fs, 1, &base);
    cv::Mat t(sz.height + base + 4, sz.width + 4, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::putText(t, opt.ylabel, {2, sz.height + 2}, font, 0.6 * fs, kAxisColor, 1, cv::LINE_AA);
    cv::Mat r;
    cv::rotate(t, r, cv::ROTATE_90_COUNTERCLOCKWISE);
    const int y = std::max(0, area.y + (area.height - r.rows) / 2);
    if (y + r.rows <= img.rows && 8 + r.cols <= img.cols) r.copyTo(img(cv::Rect(8, y, r.cols, r.rows)));
  }
}

// Pixels of `r` that the data drew on (neither the white background nor the grid).
long ink_pixels(const cv::Mat& img, const cv::Rect& r) {
  long n = 0;
  const cv::Mat sub = img(r & cv::Rect(0, 0, img.cols, img.rows));
  for (int y = 0; y < sub.rows; ++y)
    for (int x = 0; x < sub.cols; ++x) {
      const cv::Vec3b p = sub.at<cv::Vec3b>(y, x);
      const bool white = p[0] > 245 && p[1] > 245 && p[2] > 245;
      const bool grid = p[0] == kGridColor[0] && p[1] == kGridColor[1] && p[2] == kGridColor[2];
      n += !(white || grid);
    }
  return n;
}

// Legend: in the corner of the plot where the data drew least (top-right on a
// tie), on a framed white box so that lines under it stay readable.
void draw_legend(cv::Mat& img, const std::vector<PlotSeries>& series, const cv::Rect& area, int font, double fs) {
  int base = 0;
  const double lf = 0.5 * fs;
  int lw = 0, n_leg = 0;
  const int row_h = int(22 * fs);
  for (const auto& p : series)
    if (!p.label.empty()) {
      lw = std::max(lw, cv::getTextSize(p.label, font, lf, 1, &base).width);
      ++n_leg;
    }
  if (n_leg == 0) return;
  const int box_w = lw + int(40 * fs), box_h = legend_height(series, font, fs);
  const int left = area.x + 8, right = area.x + area.width - box_w - 8;
  const int top = area.y + 8, bottom = area.y + area.height - box_h - 8;
  cv::Rect box(right, top, box_w, box_h);
  long least = ink_pixels(img, box);
  for (const cv::Point c : {cv::Point(left, top), cv::Point(right, bottom), cv::Point(left, bottom)}) {
    const cv::Rect cand(c.x, c.y, box_w, box_h);
    if (const long n = ink_pixels(img, cand); n < least) least = n, box = cand;
  }
  cv::Mat sub = img(box & cv::Rect(0, 0, img.cols, img.rows));
  cv::addWeighted(sub, 0.15, cv::Mat(sub.size(), sub.type(), cv::Scalar(255, 255, 255)), 0.85, 0, sub);
  cv::rectangle(img, box, cv::Scalar(160, 160, 160), 1);
  int ly = box.y + row_h - 4;
  for (size_t k = 0; k < series.size(); ++k) {
    if (series[k].label.empty()) continue;
    const cv::Scalar col = series[k].color[0] < 0 ? palette_color(static_cast<int>(k)) : series[k].color;
    const int lx = box.x + 8;
    if (series[k].kind == PlotKind::Line)
      cv::line(img, {lx, ly - int(6 * fs)}, {lx + int(20 * fs), ly - int(6 * fs)}, col, 2, cv::LINE_AA);
    else
      cv::rectangle(img, {lx + 4, ly - int(12 * fs)}, {lx + int(16 * fs), ly}, col, -1);
    cv::putText(img, series[k].label, {lx + int(26 * fs), ly}, font, lf, kTextColor, 1, cv::LINE_AA);
    ly += row_h;
  }
}

}  // namespace

cv::Mat render_plot(const std::vector<PlotSeries>& series, const PlotOptions& opt) {
  OD_CHECK(opt.width >= 200 && opt.height >= 150, "render_plot: image too small");
  cv::Mat img(opt.height, opt.width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  const double fs = opt.font_scale;
  const int left = int(90 * fs), right = 25, top = opt.title.empty() ? 20 : int(50 * fs), bottom = int(65 * fs);
  const cv::Rect area(left, top, opt.width - left - right, opt.height - top - bottom);
  const PlotFrame frame = plot_frame(series, opt, area, font, fs);

  draw_ticks(img, frame, opt, font, fs);
  if (opt.identity_line) draw_identity_line(img, frame);
  draw_series(img, series, frame);
  cv::rectangle(img, area, kAxisColor, 1);
  draw_titles(img, opt, area, font, fs);
  draw_legend(img, series, area, font, fs);
  return img;
}

cv::Mat render_heatmap(const std::vector<std::vector<double>>& cells, const std::vector<std::string>& row_labels,
                       const std::vector<std::string>& col_labels, const PlotOptions& opt, double vmax) {
  const int rows = int(cells.size()), cols = rows ? int(cells[0].size()) : 0;
  const double fs = opt.font_scale;
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  int base = 0, label_w = 0;
  for (const auto& l : row_labels) label_w = std::max(label_w, cv::getTextSize(l, font, 0.5 * fs, 1, &base).width);
  const int left = label_w + int(60 * fs), top = int(55 * fs), bottom = int(90 * fs), right = 25;
  cv::Mat img(opt.height, opt.width, CV_8UC3, cv::Scalar(255, 255, 255));
  if (rows == 0 || cols == 0) return img;
  if (std::isnan(vmax)) {
    vmax = 0;
    for (const auto& r : cells)
      for (double v : r) vmax = std::max(vmax, v);
  }
  const double cw = double(opt.width - left - right) / cols, ch = double(opt.height - top - bottom) / rows;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const double v = cells[size_t(r)][size_t(c)];
      const double t = vmax > 0 ? std::clamp(v / vmax, 0.0, 1.0) : 0.0;
      // White to dark blue (BGR), as matplotlib's Blues.
      const cv::Scalar col(255 - 148 * t, 255 - 207 * t, 255 - 247 * t);
      const cv::Rect cell(left + int(c * cw), top + int(r * ch), int((c + 1) * cw) - int(c * cw),
                          int((r + 1) * ch) - int(r * ch));
      cv::rectangle(img, cell, col, -1);
      cv::rectangle(img, cell, cv::Scalar(220, 220, 220), 1);
      if (v > 0) {
        const std::string b = v >= 10 ? fmt::format("{:.0f}", v) : fmt::format("{:.2f}", v);
        auto sz = cv::getTextSize(b, font, 0.5 * fs, 1, &base);
        if (sz.width < cell.width - 2)
          cv::putText(img, b, {cell.x + (cell.width - sz.width) / 2, cell.y + (cell.height + sz.height) / 2}, font,
                      0.5 * fs, t > 0.5 ? cv::Scalar(255, 255, 255) : cv::Scalar(30, 30, 30), 1, cv::LINE_AA);
      }
    }
  for (int r = 0; r < rows && r < int(row_labels.size()); ++r) {
    auto sz = cv::getTextSize(row_labels[size_t(r)], font, 0.5 * fs, 1, &base);
    cv::putText(img, row_labels[size_t(r)], {left - 8 - sz.width, top + int((r + 0.5) * ch) + sz.height / 2}, font,
                0.5 * fs, cv::Scalar(40, 40, 40), 1, cv::LINE_AA);
  }
  for (int c = 0; c < cols && c < int(col_labels.size()); ++c) {
    auto sz = cv::getTextSize(col_labels[size_t(c)], font, 0.5 * fs, 1, &base);
    cv::putText(img, col_labels[size_t(c)], {left + int((c + 0.5) * cw) - sz.width / 2, top + int(rows * ch) + int(22 * fs)},
                font, 0.5 * fs, cv::Scalar(40, 40, 40), 1, cv::LINE_AA);
  }
  auto centred = [&](const std::string& s, int y, double scale) {
    auto sz = cv::getTextSize(s, font, scale, 1, &base);
    if (sz.width > opt.width - left - right) {  // too long for the matrix: shrink to fit
      scale *= double(opt.width - left - right) / sz.width;
      sz = cv::getTextSize(s, font, scale, 1, &base);
    }
    cv::putText(img, s, {left + (opt.width - left - right - sz.width) / 2, y}, font, scale, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
  };
  if (!opt.title.empty()) centred(opt.title, int(32 * fs), 0.7 * fs);
  if (!opt.xlabel.empty()) centred(opt.xlabel, opt.height - int(30 * fs), 0.6 * fs);
  if (!opt.ylabel.empty()) {
    auto sz = cv::getTextSize(opt.ylabel, font, 0.6 * fs, 1, &base);
    cv::Mat t(sz.height + base + 4, sz.width + 4, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::putText(t, opt.ylabel, {2, sz.height + 2}, font, 0.6 * fs, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::Mat r;
    cv::rotate(t, r, cv::ROTATE_90_COUNTERCLOCKWISE);
    const int y = std::max(0, top + (int(rows * ch) - r.rows) / 2);
    if (y + r.rows <= img.rows && 8 + r.cols <= img.cols) r.copyTo(img(cv::Rect(8, y, r.cols, r.rows)));
  }
  return img;
}

void histogram(const std::vector<double>& v, double lo, double hi, int bins, std::vector<double>& centres,
               std::vector<double>& counts) {
  OD_CHECK(bins > 0 && hi > lo, "histogram: need bins > 0 and hi > lo");
  centres.assign(size_t(bins), 0.0);
  counts.assign(size_t(bins), 0.0);
  const double w = (hi - lo) / bins;
  for (int b = 0; b < bins; ++b) centres[size_t(b)] = lo + (b + 0.5) * w;
  for (double x : v) {
    if (!std::isfinite(x) || x < lo || x > hi) continue;
    counts[size_t(std::min(bins - 1, int((x - lo) / w)))] += 1;
  }
}

void save_png(const std::string& path, const cv::Mat& image) {
  std::vector<uchar> buf;
  OD_CHECK(cv::imencode(".png", image, buf), "could not encode PNG for ", path);
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) make_dirs(parent.string());
  write_file_atomic(path, std::string(buf.begin(), buf.end()));
}

}  // namespace omnidist::eval
