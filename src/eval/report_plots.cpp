// The evaluation's PNG plots (PR curve, predicted vs true distance, error per bin).
#include <cmath>
#include <cstdio>

#include "omnidist/eval/plot.hpp"
#include "omnidist/eval/report.hpp"

namespace omnidist::eval {

namespace {

std::string f3(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", v);
  return b;
}

}  // namespace

void write_report_plots(const std::string& dir, const MetricsReport& r) {
  const Metrics& m = r.overall;
  {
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
    PlotOptions o;
    o.title = "Precision-recall (IoU 0.5)";
    o.xlabel = "recall";
    o.ylabel = "precision";
    o.x_min = 0, o.x_max = 1, o.y_min = 0, o.y_max = 1;
    save_png(dir + "/pr_curve.png", render_plot(s, o));
  }
  {
    PlotSeries pts{PlotKind::Scatter, "", {}, {}, {180, 119, 31, 0}, 2};
    double hi = 0;
    for (const auto& p : r.pairs)
      if (p.scored()) {
        pts.x.push_back(p.d);
        pts.y.push_back(p.d_hat);
        hi = std::max({hi, p.d, p.d_hat});
      }
    if (!r.options.distance_bins.empty()) hi = std::max(hi, r.options.distance_bins.back());
    PlotOptions o;
    o.title = "Predicted vs true distance (" + std::to_string(pts.x.size()) + " matched)";
    o.xlabel = "true distance (m)";
    o.ylabel = "predicted distance (m)";
    o.x_min = 0, o.y_min = 0, o.x_max = hi > 0 ? hi : 1, o.y_max = hi > 0 ? hi : 1;
    o.identity_line = true;
    save_png(dir + "/distance_scatter.png", render_plot({pts}, o));
  }
  {
    PlotSeries abs{PlotKind::Bar, "Abs.Err (m)", {}, {}, {180, 119, 31, 0}, 2};
    PlotSeries cw{PlotKind::Bar, "conf-weighted Abs.Err (m)", {}, {}, {14, 127, 255, 0}, 2};
    PlotOptions o;
    for (size_t i = 0; i < m.per_bin.size(); ++i) {
      abs.x.push_back(double(i));
      abs.y.push_back(m.per_bin[i].distance.abs_err);
      cw.x.push_back(double(i));
      cw.y.push_back(m.per_bin[i].distance.cw_abs_err);
      o.x_labels.push_back(m.per_bin[i].label + " (" + std::to_string(m.per_bin[i].distance.n_matched) + ")");
    }
    o.title = "Distance error per bin (matched pairs)";
    o.xlabel = "true distance bin (m)";
    o.ylabel = "error (m)";
    o.y_min = 0;
    if (o.x_labels.empty()) o.x_labels.push_back("no bins");
    save_png(dir + "/distance_bins.png", render_plot({abs, cw}, o));
  }
}

}  // namespace omnidist::eval
