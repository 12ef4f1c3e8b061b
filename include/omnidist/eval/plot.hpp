#pragma once
// A small line / scatter / bar plot drawn with OpenCV (axes, ticks, labels
// and legend via cv::putText), for the evaluation's PNGs.
//
//   PlotOptions o; o.title = "PR curve"; o.xlabel = "recall"; o.ylabel = "precision";
//   o.x_min = 0; o.x_max = 1; o.y_min = 0; o.y_max = 1;
//   cv::Mat img = render_plot({{PlotKind::Line, "person", rx, py}}, o);
//   save_png("pr_curve.png", img);
#include <limits>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace omnidist::eval {

enum class PlotKind { Line, Scatter, Bar };

struct PlotSeries {
  PlotKind kind = PlotKind::Line;
  std::string label;          ///< legend entry ("" = none)
  std::vector<double> x, y;   ///< non-finite points are skipped
  cv::Scalar color{-1, -1, -1, -1};  ///< BGR; negative = palette colour of the series index
  int thickness = 2;          ///< line width / marker radius
};

struct PlotOptions {
  static constexpr double kAuto = std::numeric_limits<double>::quiet_NaN();
  std::string title, xlabel, ylabel;
  int width = 800, height = 600;
  double x_min = kAuto, x_max = kAuto, y_min = kAuto, y_max = kAuto;  ///< NaN = from the data
  /// Categorical x axis: tick i at x = i labelled x_labels[i] (bar charts).
  std::vector<std::string> x_labels;
  bool identity_line = false;  ///< dashed y = x (predicted vs true)
  bool integer_x = false;      ///< x ticks on whole numbers only (epochs)
  double font_scale = 1.0;     ///< text size relative to the defaults
};

/// "Nice" tick values (1, 2, 5 × 10^k steps) covering [lo, hi].
std::vector<double> nice_ticks(double lo, double hi, int target = 6);
/// Distinct colour number i (BGR).
cv::Scalar palette_color(int i);
/// The plot as a BGR image of width × height.
cv::Mat render_plot(const std::vector<PlotSeries>& series, const PlotOptions& opt);
/// A matrix as coloured cells with the value printed in each (confusion
/// matrix): rows top to bottom, columns left to right; `vmax` NaN = max value.
cv::Mat render_heatmap(const std::vector<std::vector<double>>& cells, const std::vector<std::string>& row_labels,
                       const std::vector<std::string>& col_labels, const PlotOptions& opt,
                       double vmax = PlotOptions::kAuto);
/// Histogram of `v` (non-finite skipped) as bar heights over `bins` equal bins
/// of [lo, hi]: returns bin centres and counts.
void histogram(const std::vector<double>& v, double lo, double hi, int bins, std::vector<double>& centres,
               std::vector<double>& counts);
/// PNG, written atomically (parent folder created).
void save_png(const std::string& path, const cv::Mat& image);

}  // namespace omnidist::eval
