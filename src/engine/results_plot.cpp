// results.png: the run's curves (losses, detection metrics, distance errors,
// learning rates) read back from results.csv, so a resumed run plots its whole
// history.
#include "omnidist/engine/results_plot.hpp"

#include <opencv2/core.hpp>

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

}  // namespace

bool plot_results(const std::string& csv_path, const std::string& png_path) {
  std::vector<std::string> order;
  auto cols = read_columns(csv_path, order);
  if (!cols.count("epoch") || cols["epoch"].empty()) return false;
  std::vector<double> x;
  for (double e : cols["epoch"]) x.push_back(e + 1);
  struct Panel {
    std::string title, ylabel;
    std::vector<std::string> prefixes;
  };
  const std::vector<Panel> panels = {
      {"training loss", "weighted loss", {"train/"}},
      {"validation loss", "weighted loss", {"val/"}},
      {"detection", "metric", {"metrics/precision", "metrics/recall", "metrics/map50", "fitness"}},
      {"distance error", "metres / relative", {"metrics/abs_err", "metrics/w_err"}},
      {"learning rate", "lr", {"lr"}},
      {"throughput", "images/s", {"images_per_s"}},
  };
  std::vector<cv::Mat> tiles;
  for (const auto& p : panels) {
    std::vector<eval::PlotSeries> series;
    for (const auto& name : order) {
      bool match = false;
      for (auto& pre : p.prefixes) match |= name.rfind(pre, 0) == 0;
      if (!match || name == "train/total" || name == "val/total") continue;
      const auto& y = cols[name];
      bool any = false;
      for (double v : y) any |= std::isfinite(v) && v != 0;
      if (!any) continue;
      eval::PlotSeries s;
      s.label = name;
      for (size_t i = 0; i < x.size() && i < y.size(); ++i)
        if (std::isfinite(y[i])) {  // epochs without validation: join the validated ones
          s.x.push_back(x[i]);
          s.y.push_back(y[i]);
        }
      series.push_back(s);
    }
    eval::PlotOptions o;
    o.title = p.title;
    o.xlabel = "epoch";
    o.ylabel = p.ylabel;
    o.width = 640;
    o.height = 420;
    if (series.empty()) {  // keep the grid regular: an empty panel says so
      eval::PlotSeries s;
      s.label = "(no data yet)";
      series.push_back(s);
    }
    tiles.push_back(eval::render_plot(series, o));
  }
  cv::Mat row0, row1, grid;
  cv::hconcat(std::vector<cv::Mat>{tiles[0], tiles[1], tiles[2]}, row0);
  cv::hconcat(std::vector<cv::Mat>{tiles[3], tiles[4], tiles[5]}, row1);
  cv::vconcat(row0, row1, grid);
  eval::save_png(png_path, grid);
  return true;
}

}  // namespace omnidist::engine
