#include "omnidist/engine/batch_plots.hpp"

#include <fmt/format.h>

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/labels.hpp"
#include "omnidist/eval/plot.hpp"
#include "omnidist/model/anchor_layout.hpp"

namespace omnidist::engine {

namespace {

// Box with its label on a filled tag, kept inside the tile (above the box
// when there is room, else inside its top edge).
void labelled_box(cv::Mat& img, cv::Rect2d r, const std::string& text, const cv::Scalar& col, double scale) {
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  cv::rectangle(img, cv::Point(cvRound(r.x), cvRound(r.y)), cv::Point(cvRound(r.x + r.width), cvRound(r.y + r.height)),
                col, 2, cv::LINE_AA);
  int base = 0;
  const auto sz = cv::getTextSize(text, font, scale, 1, &base);
  const int h = sz.height + base + 2;
  const int x = std::clamp(cvRound(r.x), 0, std::max(0, img.cols - sz.width - 2));
  int y = cvRound(r.y) - h;
  if (y < 0) y = std::clamp(cvRound(r.y), 0, std::max(0, img.rows - h));
  cv::rectangle(img, cv::Rect(x, y, sz.width + 2, h), col, -1);
  cv::putText(img, text, {x + 1, y + sz.height + 1}, font, scale, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
}

std::string label_text(const std::vector<std::string>& names, int c, double score, double d) {
  std::string s = c >= 0 && c < int(names.size()) ? names[size_t(c)] : std::to_string(c);
  if (score >= 0) s += fmt::format(" {:.2f}", score);
  if (d >= 0) s += fmt::format(" {:.1f}m", d);
  return s;
}

}  // namespace

cv::Mat batch_mosaic(const data::Batch& b, const std::vector<std::string>& names, const std::vector<at::Tensor>* preds,
                     double conf, int max_images, int max_side) {
  const int n = int(std::min<int64_t>(b.images.size(0), max_images));
  OD_CHECK(n > 0, "batch_mosaic: empty batch");
  const int H = int(b.images.size(2)), W = int(b.images.size(3));
  const int cols = int(std::ceil(std::sqrt(double(n)))), rows = (n + cols - 1) / cols;
  // Small network images are enlarged (tiles of >= 400 px) so that the labels stay legible.
  const double s = std::min(std::max(1.0, 400.0 / std::max(W, H)), double(max_side) / std::max(cols * W, rows * H));
  const int tw = std::max(1, int(W * s)), th = std::max(1, int(H * s));
  cv::Mat mosaic(rows * th, cols * tw, CV_8UC3, cv::Scalar(255, 255, 255));
  auto imgs = (b.images.slice(0, 0, n).detach().cpu().clamp(0, 1) * 255).to(torch::kUInt8).permute({0, 2, 3, 1}).contiguous();
  auto tg = b.targets.detach().cpu().to(torch::kFloat).contiguous();
  const double scale = std::clamp(0.45 * tw / 320.0, 0.35, 0.7);
  for (int i = 0; i < n; ++i) {
    cv::Mat rgb(H, W, CV_8UC3, imgs[i].data_ptr<uint8_t>());
    cv::Mat tile;
    cv::cvtColor(rgb, tile, cv::COLOR_RGB2BGR);
    if (s != 1) cv::resize(tile, tile, {tw, th}, 0, 0, s < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
    if (preds) {
      auto p = (*preds)[size_t(i)].detach().cpu().to(torch::kFloat).contiguous();
      for (int64_t k = 0; k < p.size(0); ++k) {
        auto a = p[k];
        using L = model::AnchorLayout;
        const double sc = a[L::kDetScore].item<double>();
        if (sc <= conf) continue;
        const int c = int(a[L::kDetClass].item<double>());
        const double d = p.size(1) > L::kDetExtras ? a[L::kDetExtras].item<double>() : -1;  // the distance is the first extra
        const cv::Rect2d r(a[0].item<double>() * s, a[1].item<double>() * s, (a[2] - a[0]).item<double>() * s,
                           (a[3] - a[1]).item<double>() * s);
        labelled_box(tile, r, label_text(names, c, sc, d), eval::palette_color(c), scale);
      }
    } else {
      for (int64_t k = 0; k < tg.size(0); ++k) {
        auto a = tg[k];
        if (int(a[0].item<double>()) != i) continue;
        const int c = int(a[1].item<double>());
        const double cx = a[2].item<double>() * tw, cy = a[3].item<double>() * th;
        const double w = a[4].item<double>() * tw, h = a[5].item<double>() * th;
        labelled_box(tile, {cx - w / 2, cy - h / 2, w, h}, label_text(names, c, -1, a[6].item<double>()),
                     eval::palette_color(c), scale);
      }
    }
    const std::string stem = i < int(b.info.size()) ? b.info[size_t(i)].stem : "";
    cv::putText(tile, stem, {4, th - 6}, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
    cv::putText(tile, stem, {4, th - 6}, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(30, 30, 30), 1, cv::LINE_AA);
    tile.copyTo(mosaic(cv::Rect((i % cols) * tw, (i / cols) * th, tw, th)));
    cv::rectangle(mosaic, cv::Rect((i % cols) * tw, (i / cols) * th, tw, th), cv::Scalar(255, 255, 255), 2);
  }
  return mosaic;
}

namespace {

eval::PlotOptions label_plot_options() {
  eval::PlotOptions base;
  base.width = 800, base.height = 600, base.font_scale = 1.15;
  return base;
}

cv::Mat class_count_tile(const data::Dataset& ds, const std::vector<double>& counts, size_t n_labels) {
  const int nc = ds.config().nc();
  eval::PlotSeries bars{eval::PlotKind::Bar, "", {}, {}, {180, 119, 31, 0}, 2};
  eval::PlotOptions o = label_plot_options();
  for (int c = 0; c < nc; ++c) {
    bars.x.push_back(c);
    bars.y.push_back(counts[size_t(c)]);
    o.x_labels.push_back(c < int(ds.config().names.size()) ? ds.config().names[size_t(c)] : std::to_string(c));
  }
  o.title = "Labels per class (" + std::to_string(n_labels) + " in " + std::to_string(ds.size()) + " images)";
  o.xlabel = "class";
  o.ylabel = "labels";
  o.y_min = 0;
  return eval::render_plot({bars}, o);
}

// 25 bins over [0, hi] drawn as a step outline (bars would need categorical x).
cv::Mat histogram_tile(const std::vector<double>& v, double hi, const std::string& title, const std::string& xl,
                       cv::Scalar col) {
  std::vector<double> c, k;
  eval::histogram(v, 0, hi, 25, c, k);
  eval::PlotOptions o = label_plot_options();
  o.title = title;
  o.xlabel = xl;
  o.ylabel = "labels";
  o.x_min = 0, o.x_max = hi, o.y_min = 0;
  eval::PlotSeries st{eval::PlotKind::Line, "", {}, {}, col, 2};
  const double w = hi / 25;
  for (size_t i = 0; i < c.size(); ++i) {
    st.x.insert(st.x.end(), {c[i] - w / 2, c[i] - w / 2, c[i] + w / 2, c[i] + w / 2});
    st.y.insert(st.y.end(), {0, k[i], k[i], 0});
  }
  return eval::render_plot({st}, o);
}

}  // namespace

cv::Mat label_statistics(const data::Dataset& ds, double d_max) {
  const int nc = ds.config().nc();
  std::vector<double> counts(size_t(std::max(nc, 1)), 0.0), ws, hs, ds_m;
  const cv::Size unit(10000, 10000);  // labels are normalised: read them in units of 1e-4 image
  for (size_t i = 0; i < ds.size(); ++i) {
    auto objs = data::read_labels(ds.ref(i).labels, unit, nullptr, nc);
    if (!objs) continue;
    for (const auto& o : *objs) {
      if (o.cls >= 0 && o.cls < int(counts.size())) counts[size_t(o.cls)] += 1;
      ws.push_back(o.box.width / unit.width);
      hs.push_back(o.box.height / unit.height);
      if (o.distance >= 0) ds_m.push_back(o.distance);
    }
  }
  std::vector<cv::Mat> tiles{class_count_tile(ds, counts, ws.size())};
  double wmax = 0.05;
  for (double v : ws) wmax = std::max(wmax, v);
  for (double v : hs) wmax = std::max(wmax, v);
  tiles.push_back(histogram_tile(ws, wmax, "Box width", "width (fraction of image width)", {180, 119, 31}));
  tiles.push_back(histogram_tile(hs, wmax, "Box height", "height (fraction of image height)", {14, 127, 255}));
  double dm = d_max > 0 ? d_max : 1;
  for (double v : ds_m) dm = std::max(dm, v);
  tiles.push_back(histogram_tile(ds_m, dm, "Distance (" + std::to_string(ds_m.size()) + " labels with a distance)",
                                 "distance (m)", {44, 160, 44}));
  cv::Mat r0, r1, grid;
  cv::hconcat(std::vector<cv::Mat>{tiles[0], tiles[1]}, r0);
  cv::hconcat(std::vector<cv::Mat>{tiles[2], tiles[3]}, r1);
  cv::vconcat(r0, r1, grid);
  return grid;
}

std::string encode_jpg(const cv::Mat& bgr) {
  std::vector<uchar> buf;
  OD_CHECK(cv::imencode(".jpg", bgr, buf, {cv::IMWRITE_JPEG_QUALITY, 90}), "could not encode JPEG");
  return std::string(buf.begin(), buf.end());
}

void save_jpg(const std::string& path, const cv::Mat& bgr) { write_file_atomic(path, encode_jpg(bgr)); }

}  // namespace omnidist::engine
