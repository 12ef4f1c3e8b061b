#pragma once
// Files of an evaluation (docs/metrics.md "Outputs"):
//   metrics.json    settings, overall, per_class, per_bin, per_group
//   per_image.csv   image,group,class,name,score,iou,d,d_hat for every matched pair
//   pr_curve.png, distance_scatter.png, distance_bins.png
#include <string>

#include "omnidist/data/json.hpp"
#include "omnidist/eval/metrics.hpp"

namespace omnidist::eval {

/// The report as JSON; `settings` (an object) is stored under "settings".
data::Json to_json(const MetricsReport& r, const data::Json& settings = data::Json::Object{});
/// One stream's metrics (the shape of "overall" plus per_class/per_bin).
data::Json to_json(const Metrics& m);
/// Indented JSON text (keys sorted; NaN/inf written as null).
std::string pretty_json(const data::Json& j, int indent = 2);

std::string per_image_csv(const MetricsReport& r);

/// Writes metrics.json, per_image.csv and (when `plots`) the PNG plots into
/// `dir` (created), atomically. Returns the path of metrics.json.
std::string write_report(const std::string& dir, const MetricsReport& r, const data::Json& settings,
                         bool plots = true);

/// pr_curve.png, distance_scatter.png and distance_bins.png into `dir`.
void write_report_plots(const std::string& dir, const MetricsReport& r);

}  // namespace omnidist::eval
