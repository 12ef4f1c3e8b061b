// results.png: the run's curves (losses, detection metrics, distance errors,
// learning rates) read back from results.csv, so a resumed run plots its whole
// history.
#include "omnidist/engine/results_plot.hpp"

#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "omnidist/eval/plot.hpp"

namespace omnidist::engine {

namespace {

std::map<std::string, std::vector<double>> read_columns(const std::string& csv, std::vector<std::string>& order) {
  std::map<std::string, std::vector<double>> cols;
  std::ifstream f(csv);
  std::string line;
  if (!std::getline(f, line)) return cols;
  std::stringstream hs(line);
  for (std::string c; std::getline(hs, c, ',');) order.push_back(c);
  while (std::getline(f, line)) {
    std::stringstream ls(line);
    size_t k = 0;
    for (std::string c; std::getline(ls, c, ',') && k < order.size(); ++k) {
      double v = NAN;
      try {
        v = std::stod(c);
      } catch (...) {
      }
      cols[order[k]].push_back(v);
    }
    for (; k < order.size(); ++k) cols[order[k]].push_back(NAN);  // trailing empty cells
  }
  return cols;
}

// One unit per panel; series named for people, not by their csv keys.
struct Panel {
  std::string title, ylabel;
  std::vector<std::pair<std::string, std::string>> series;  // csv key, legend
};

const std::vector<Panel>& panels() {
  static const std::vector<Panel> p = {
      {"Training loss", "loss (weighted)",
       {{"train/box", "box"}, {"train/obj", "objectness"}, {"train/cls", "class"}, {"train/dist", "distance"},
        {"train/height", "camera height"}}},
      {"Validation loss", "loss (weighted)",
       {{"val/box", "box"}, {"val/obj", "objectness"}, {"val/cls", "class"}, {"val/dist", "distance"},
        {"val/height", "camera height"}}},
      {"Detection", "score (0-1)",
       {{"metrics/precision", "precision"}, {"metrics/recall", "recall"}, {"metrics/map50", "mAP@0.5"},
        {"metrics/map50_95", "mAP@0.5:0.95"}}},
      {"Fitness (best.ckpt criterion)", "fitness", {{"fitness", "fitness"}}},
      {"Distance error", "Abs.Err (m)", {{"metrics/abs_err", "mean |d_hat - d|"}}},
      {"Relative distance error", "W.Err (fraction of d)", {{"metrics/w_err", "W.Err"}}},
      {"Learning rate", "learning rate",
       {{"lr0", "BatchNorm weights"}, {"lr1", "weights (decay)"}, {"lr2", "biases"}}},
      {"Throughput", "images / s", {{"images_per_s", "training"}}},
  };
  return p;
}

// A y range with a free band above the curves as tall as the legend, so the
// legend (drawn in the corner the curves leave most free) covers none of them
// (a loss curve that stays near its maximum the whole run, as the box loss).
void leave_legend_room(const std::vector<eval::PlotSeries>& series, eval::PlotOptions& o) {
  double lo = INFINITY, hi = -INFINITY;
  int labels = 0;
  for (const auto& s : series) {
    labels += !s.label.empty();
    for (double v : s.y)
      if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  }
  if (!std::isfinite(lo) || !(hi > lo)) return;  // flat or empty: render_plot's own range
  const double area_h = o.height - 50 * o.font_scale - 65 * o.font_scale;    // render_plot's plot area
  const double legend_h = labels * int(22 * o.font_scale) + 8 + 16;           // its legend box and margins
  const double band = std::min(0.6, legend_h / area_h);
  const double span = hi - lo;
  o.y_min = lo >= 0 ? std::max(0.0, lo - 0.05 * span) : lo - 0.05 * span;  // losses stay above 0
  o.y_max = o.y_min + (hi + 0.05 * span - o.y_min) / (1.0 - band);
}

cv::Mat render_panel(const Panel& p, std::map<std::string, std::vector<double>>& cols, const std::vector<double>& x) {
  std::vector<eval::PlotSeries> series;
  for (size_t si = 0; si < p.series.size(); ++si) {
    const auto& [key, legend] = p.series[si];
    if (!cols.count(key)) continue;
    const auto& y = cols[key];
    bool any = false;
    for (double v : y) any |= std::isfinite(v);
    if (!any) continue;
    eval::PlotSeries s;
    s.label = legend;
    s.color = eval::palette_color(static_cast<int>(si));  // a quantity keeps its colour when others are absent
    // Missing epochs (no validation) stay NaN: the line breaks there instead of bridging.
    for (size_t i = 0; i < x.size() && i < y.size(); ++i) {
      s.x.push_back(x[i]);
      s.y.push_back(y[i]);
    }
    series.push_back(s);
  }
  eval::PlotOptions o;
  o.title = p.title;
  o.xlabel = "epoch";
  o.ylabel = p.ylabel;
  o.width = 720;
  o.height = 480;
  o.font_scale = 1.1;
  o.integer_x = true;
  if (p.title == "Detection") o.y_min = 0, o.y_max = 1.02;  // scores live in [0, 1]
  else if (!series.empty()) leave_legend_room(series, o);
  if (series.empty()) {  // keep the grid regular: an empty panel says so
    o.x_min = x.front() - 0.04 * std::max(1.0, x.back() - x.front());  // the same epochs as its neighbours
    o.x_max = x.back() + 0.04 * std::max(1.0, x.back() - x.front());
    eval::PlotSeries s;
    s.label = "(not computed)";
    series.push_back(s);
  }
  return eval::render_plot(series, o);
}

}  // namespace

bool plot_results(const std::string& csv_path, const std::string& png_path) {
  std::vector<std::string> order;
  auto cols = read_columns(csv_path, order);
  if (!cols.count("epoch") || cols["epoch"].empty()) return false;
  std::vector<double> x;
  for (double e : cols["epoch"]) x.push_back(e);  // results.csv counts epochs from 1
  std::vector<cv::Mat> tiles;
  for (const auto& p : panels()) tiles.push_back(render_panel(p, cols, x));
  cv::Mat row0, row1, grid;
  cv::hconcat(std::vector<cv::Mat>{tiles[0], tiles[1], tiles[2], tiles[3]}, row0);
  cv::hconcat(std::vector<cv::Mat>{tiles[4], tiles[5], tiles[6], tiles[7]}, row1);
  cv::vconcat(row0, row1, grid);
  eval::save_png(png_path, grid);
  return true;
}

}  // namespace omnidist::engine
