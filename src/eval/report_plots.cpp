// The evaluation's PNG plots: PR curve, F1/P/R-confidence curves, confusion
// matrix, predicted vs true distance per class, distance-error histogram and
// error per bin. Drawn at 1.5x the default size so they stay readable when
// shrunk to a paper column.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "omnidist/eval/plot.hpp"
#include "omnidist/eval/report.hpp"

namespace omnidist::eval {

namespace {

std::string f3(double v) {
  return std::isfinite(v) ? fmt::format("{:.3f}", v) : "n/a";
}


std::string class_name(const MetricsReport& r, int c) {
  return c >= 0 && c < static_cast<int>(r.options.names.size()) ? r.options.names[size_t(c)] : std::to_string(c);
}

PlotOptions big(const std::string& title, const std::string& xlabel, const std::string& ylabel) {
  PlotOptions o;
  o.title = title;
  o.xlabel = xlabel;
  o.ylabel = ylabel;
  o.width = 1200;
  o.height = 900;
  o.font_scale = 1.5;
  return o;
}

// P, R or F1 against the confidence threshold, one line per class and their mean.
void confidence_curve(const std::string& path, const MetricsReport& r, int which) {
  const Metrics& m = r.overall;
  static const char* kName[] = {"Precision", "Recall", "F1"};
  std::vector<PlotSeries> s;
  std::vector<double> mean(m.ap.grid.size(), 0.0);
  for (const auto& ca : m.ap.classes) {
    const auto& y = which == 0 ? ca.p_curve : which == 1 ? ca.r_curve : ca.f1_curve;
    if (y.size() != mean.size()) continue;
    s.push_back({PlotKind::Line, s.size() < 8 ? class_name(r, ca.cls) : "", m.ap.grid, y, {-1, -1, -1, -1}, 1});
    for (size_t i = 0; i < mean.size(); ++i) mean[i] += y[i] / double(m.ap.classes.size());
  }
  std::string label = "all classes";
  if (!mean.empty()) {
    const size_t b = size_t(std::clamp(m.ap.best_index, 0, int(mean.size()) - 1));
    label += " " + f3(mean[b]) + " at " + f3(m.ap.grid[b]);
  }
  if (!m.ap.classes.empty()) s.push_back({PlotKind::Line, label, m.ap.grid, mean, {180, 60, 0}, 3});
  if (s.empty()) s.push_back({PlotKind::Line, "(no ground truth)", {}, {}, {-1, -1, -1, -1}, 1});
  PlotOptions o = big(std::string(kName[which]) + "-confidence curve", "confidence", kName[which]);
  o.x_min = 0, o.x_max = 1, o.y_min = 0, o.y_max = 1.02;
  save_png(path, render_plot(s, o));
}

}  // namespace

void write_confusion_plot(const std::string& path, const MetricsReport& r) {
  std::vector<std::string> labels = r.options.names;
  labels.push_back("background");
  // Normalise the stored counts the way ConfusionMatrix::normalised() does.
  std::vector<std::vector<double>> cells(r.confusion.size(), std::vector<double>(r.confusion.size(), 0.0));
  for (size_t c = 0; c < r.confusion.size(); ++c) {
    long sum = 0;
    for (size_t k = 0; k < r.confusion.size(); ++k) sum += r.confusion[k][c];
    for (size_t k = 0; k < r.confusion.size() && sum > 0; ++k) cells[k][c] = double(r.confusion[k][c]) / sum;
  }
  PlotOptions o = big("Confusion matrix (columns sum to 1)", "true class   (score > 0.25, IoU > 0.45)",
                      "predicted class");
  const int n = static_cast<int>(labels.size());
  o.width = std::max(900, 160 + 110 * n);
  o.height = std::max(800, 200 + 90 * n);
  save_png(path, render_heatmap(cells, labels, labels, o, 1.0));
}

void write_confusion_counts_plot(const std::string& path, const MetricsReport& r) {
  std::vector<std::string> labels = r.options.names;
  labels.push_back("background");
  std::vector<std::vector<double>> cells(r.confusion.size(), std::vector<double>(r.confusion.size(), 0.0));
  for (size_t k = 0; k < r.confusion.size(); ++k)
    for (size_t c = 0; c < r.confusion.size(); ++c) cells[k][c] = double(r.confusion[k][c]);
  PlotOptions o = big("Confusion matrix (counts)", "true class   (score > 0.25, IoU > 0.45)", "predicted class");
  const int n = static_cast<int>(labels.size());
  o.width = std::max(900, 160 + 110 * n);
  o.height = std::max(800, 200 + 90 * n);
  save_png(path, render_heatmap(cells, labels, labels, o));
}

namespace {

// Precision against recall at IoU 0.5, one line per class and their mean.
void pr_curve_plot(const std::string& path, const MetricsReport& r, const std::string& of_model) {
  const Metrics& m = r.overall;
  std::vector<PlotSeries> s;
  std::vector<double> mean(m.ap.grid.size(), 0.0);
  for (const auto& ca : m.ap.classes) {
    const std::string name = ca.cls < static_cast<int>(r.options.names.size()) ? r.options.names[ca.cls]
                                                                                : std::to_string(ca.cls);
    // With many classes the legend would cover the plot: label the first few only.
    s.push_back({PlotKind::Line, s.size() < 8 ? name + " " + f3(ca.ap.empty() ? 0 : ca.ap[0]) : "", m.ap.grid,
                 ca.pr_curve, {-1, -1, -1, -1}, 1});
    for (size_t i = 0; i < mean.size(); ++i) mean[i] += ca.pr_curve[i] / m.ap.classes.size();
  }
  if (m.ap.classes.size() > 1)
    s.push_back({PlotKind::Line, "all classes " + f3(m.map50) + " mAP@0.5", m.ap.grid, mean, {180, 60, 0}, 3});
  PlotOptions o = big("Precision-recall curve (IoU 0.5)" + of_model, "recall", "precision");
  o.x_min = 0, o.x_max = 1, o.y_min = 0, o.y_max = 1.02;
  save_png(path, render_plot(s, o));
}

// Predicted against true distance of the matched pairs, one colour per class.
void distance_scatter_plot(const std::string& path, const MetricsReport& r, const std::string& of_model) {
  std::map<int, PlotSeries> per;
  double hi = 0;
  long n = 0;
  for (const auto& p : r.pairs)
    if (p.scored()) {
      auto& s = per[p.cls];
      s.kind = PlotKind::Scatter;
      s.x.push_back(p.d);
      s.y.push_back(p.d_hat);
      s.thickness = 3;
      hi = std::max({hi, p.d, p.d_hat});
      ++n;
    }
  std::vector<PlotSeries> s;
  for (auto& [c, ps] : per) {
    ps.label = class_name(r, c) + " (" + std::to_string(ps.x.size()) + ")";
    ps.color = palette_color(c);
    s.push_back(ps);
  }
  if (s.empty()) s.push_back({PlotKind::Scatter, "(no matched pairs)", {}, {}, {-1, -1, -1, -1}, 2});
  if (!r.options.distance_bins.empty()) hi = std::max(hi, r.options.distance_bins.back());
  PlotOptions o = big("Predicted vs true distance" + of_model + " (" + std::to_string(n) + " matched)",
                      "true distance (m)", "predicted distance (m)");
  o.x_min = 0, o.y_min = 0, o.x_max = hi > 0 ? hi * 1.02 : 1, o.y_max = hi > 0 ? hi * 1.02 : 1;
  o.identity_line = true;
  save_png(path, render_plot(s, o));
}

// Histogram of the signed error d_hat - d: bias and spread at a glance.
void distance_error_hist_plot(const std::string& path, const MetricsReport& r, const std::string& of_model) {
  const Metrics& m = r.overall;
  std::vector<double> err;
  double lim = 0;
  for (const auto& p : r.pairs)
    if (p.scored()) {
      err.push_back(p.d_hat - p.d);
      lim = std::max(lim, std::fabs(p.d_hat - p.d));
    }
  lim = lim > 0 ? lim * 1.05 : 1.0;
  std::vector<double> c, k;
  histogram(err, -lim, lim, 31, c, k);
  PlotSeries bars{PlotKind::Line, "", {}, {}, {180, 119, 31, 0}, 2};
  PlotOptions o = big("Distance error" + of_model + " (" + std::to_string(err.size()) + " matched; Abs.Err " +
                          f3(m.distance.abs_err) + " m)",
                      "predicted - true distance (m)", "matched pairs");
  o.y_min = 0;
  o.x_min = -lim, o.x_max = lim;
  // Step outline of the bins on a metric x axis.
  const double w = 2 * lim / double(c.size());
  for (size_t i = 0; i < c.size(); ++i) {
    bars.x.insert(bars.x.end(), {c[i] - w / 2, c[i] - w / 2, c[i] + w / 2, c[i] + w / 2});
    bars.y.insert(bars.y.end(), {0, k[i], k[i], 0});
  }
  save_png(path, render_plot({bars}, o));
}

// Abs.Err and confidence-weighted Abs.Err per true-distance bin.
void distance_bins_plot(const std::string& path, const MetricsReport& r, const std::string& of_model) {
  const Metrics& m = r.overall;
  PlotSeries abs{PlotKind::Bar, "Abs.Err (m)", {}, {}, {180, 119, 31, 0}, 2};
  PlotSeries cw{PlotKind::Bar, "conf-weighted Abs.Err (m)", {}, {}, {14, 127, 255, 0}, 2};
  PlotOptions o = big("Distance error per bin" + of_model + " (matched pairs)", "true distance bin (m)", "error (m)");
  for (size_t i = 0; i < m.per_bin.size(); ++i) {
    abs.x.push_back(double(i));
    abs.y.push_back(m.per_bin[i].distance.abs_err);
    cw.x.push_back(double(i));
    cw.y.push_back(m.per_bin[i].distance.cw_abs_err);
    o.x_labels.push_back(m.per_bin[i].label + " (" + std::to_string(m.per_bin[i].distance.n_matched) + ")");
  }
  o.y_min = 0;
  if (o.x_labels.empty()) o.x_labels.push_back("no bins");
  save_png(path, render_plot({abs, cw}, o));
}

}  // namespace

void write_report_plots(const std::string& dir, const MetricsReport& r, const std::string& model) {
  const std::string of_model = model.empty() ? "" : " - " + model;
  pr_curve_plot(dir + "/pr_curve.png", r, of_model);
  confidence_curve(dir + "/P_curve.png", r, 0);
  confidence_curve(dir + "/R_curve.png", r, 1);
  confidence_curve(dir + "/F1_curve.png", r, 2);
  write_confusion_plot(dir + "/confusion_matrix.png", r);
  write_confusion_counts_plot(dir + "/confusion_matrix_counts.png", r);
  distance_scatter_plot(dir + "/distance_scatter.png", r, of_model);
  distance_error_hist_plot(dir + "/distance_error_hist.png", r, of_model);
  distance_bins_plot(dir + "/distance_bins.png", r, of_model);
  if (r.intervals) write_reliability_plot(dir + "/reliability.png", *r.intervals, model);
}

void write_reliability_plot(const std::string& path, const IntervalMetrics& m, const std::string& model) {
  PlotSeries s{PlotKind::Line, "calibrated head (" + std::to_string(m.n) + " pairs)", m.nominal, m.empirical,
               palette_color(0), 2};
  PlotSeries dots = s;
  dots.kind = PlotKind::Scatter, dots.label = "", dots.thickness = 4;
  PlotOptions o = big("Distance interval coverage" + (model.empty() ? "" : " - " + model), "nominal coverage",
                      "empirical coverage (test)");
  o.x_min = 0, o.x_max = 1, o.y_min = 0, o.y_max = 1;
  o.identity_line = true;
  save_png(path, render_plot({s, dots}, o));
}

}  // namespace omnidist::eval
