#pragma once
// Files of an evaluation (docs/metrics.md "Outputs"):
//   metrics.json    settings, overall, per_class, per_bin, per_group
//   per_image.csv   image,group,class,name,score,iou,d,d_hat for every matched pair
//   pr_curve.png, P/R/F1_curve.png, confusion_matrix(_counts).png, distance_scatter.png,
//   distance_error_hist.png, distance_bins.png
#include <string>

#include "omnidist/core/json_io.hpp"
#include "omnidist/eval/metrics.hpp"

namespace omnidist::eval {

/// The report as JSON; `settings` (an object) is stored under "settings".
Json to_json(const MetricsReport& r, const Json& settings = Json::object());
/// One stream's metrics (the shape of "overall" plus per_class/per_bin).
Json to_json(const Metrics& m);

std::string per_image_csv(const MetricsReport& r);

/// Writes metrics.json, per_image.csv and (when `plots`) the PNG plots into
/// `dir` (created), atomically. Returns the path of metrics.json.
std::string write_report(const std::string& dir, const MetricsReport& r, const Json& settings,
                         bool plots = true);

/// pr_curve.png, P_curve.png, R_curve.png, F1_curve.png, confusion_matrix.png,
/// confusion_matrix_counts.png, distance_scatter.png, distance_error_hist.png and distance_bins.png into
/// `dir`; `model` (e.g. "Y7-D" or the weights file) goes into the titles.
void write_report_plots(const std::string& dir, const MetricsReport& r, const std::string& model = "");
/// reliability.png: empirical against nominal coverage of the calibrated
/// distance intervals (and of the constant-width baseline's).
void write_reliability_plot(const std::string& path, const IntervalMetrics& m, const std::string& model = "");
/// confusion_matrix.png alone (normalised per true class, background row/column).
void write_confusion_plot(const std::string& path, const MetricsReport& r);
/// confusion_matrix_counts.png: the same pairs as counts (how many, not which share).
void write_confusion_counts_plot(const std::string& path, const MetricsReport& r);

}  // namespace omnidist::eval
