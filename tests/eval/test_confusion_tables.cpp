// Confusion matrix (hand-worked pairs), console tables and the histogram helper.
#include <catch2/catch.hpp>

#include <cmath>

#include <opencv2/core.hpp>

#include "omnidist/eval/confusion.hpp"
#include "omnidist/eval/console_table.hpp"
#include "omnidist/eval/metrics.hpp"
#include "omnidist/eval/plot.hpp"

using namespace omnidist::eval;

TEST_CASE("ConfusionMatrix pairs class-agnostically by IoU, with background row and column", "[eval][confusion]") {
  ConfusionMatrix cm(2);  // conf 0.25, IoU 0.45
  ImageRecord rec;
  rec.truths = {{0, 0, 0, 10, 10, -1}, {1, 20, 0, 30, 10, -1}, {1, 50, 50, 60, 60, -1}};
  rec.detections = {
      {0, 0, 10, 10, 0.9f, 0, -1},    // on truth 0, right class           -> [0][0]
      {20, 0, 30, 9, 0.8f, 0, -1},    // on truth 1 (IoU 0.9), wrong class -> [0][1]
      {21, 0, 30, 10, 0.7f, 1, -1},   // also on truth 1 but truth taken   -> background column [1][2]
      {80, 80, 90, 90, 0.6f, 1, -1},  // on nothing                        -> [1][2]
      {50, 50, 60, 60, 0.1f, 1, -1},  // below conf 0.25: ignored, truth 2 missed -> [2][1]
  };
  cm.process(rec);
  const auto& m = cm.counts();
  REQUIRE(m.size() == 3);
  CHECK(m[0][0] == 1);
  CHECK(m[0][1] == 1);
  CHECK(m[1][2] == 2);
  CHECK(m[2][1] == 1);
  CHECK(m[1][1] == 0);
  long total = 0;
  for (auto& r : m)
    for (long v : r) total += v;
  CHECK(total == 5);  // 3 truths + 2 unmatched detections
  const auto n = cm.normalised();
  CHECK(n[0][1] == Approx(0.5));
  CHECK(n[2][1] == Approx(0.5));
  CHECK(n[1][2] == Approx(1.0));
  CHECK(n[0][0] == Approx(1.0));
}

TEST_CASE("console tables: fixed columns, en dash for values not computed", "[eval][table]") {
  CHECK(cell(NAN, 3) == "\xE2\x80\x93");
  CHECK(cell(0.12345, 3) == "0.123");
  const std::string h = epoch_header(), r = epoch_row({{"train/box", 0.5}, {"time_s", 2.25}}, "3/50");
  CHECK(h.rfind("Epoch", 0) == 0);
  CHECK(r.rfind("3/50", 0) == 0);
  CHECK(r.find("0.5000") != std::string::npos);
  CHECK(r.find("2.2") != std::string::npos);
  // Same display width (the dash is one column but three bytes).
  auto cols = [](const std::string& s) {
    size_t n = 0;
    for (unsigned char c : s) n += (c & 0xC0) != 0x80;
    return n;
  };
  CHECK(cols(h) == cols(r));
  Metrics m;
  m.n_images = 4;
  m.n_gt = 3;
  m.per_class = {ClassMetrics{0, "person", 2, 1, true, 0.5, 0.25, 0.4, 0.2, {}},
                 ClassMetrics{1, "car", 1, 0, true, 0, 0, 0, 0, {}}};
  m.per_class[0].n_images = 2;
  m.per_class[1].n_images = 1;
  const std::string t = class_table(m);
  CHECK(t.find("person") != std::string::npos);
  CHECK(t.find("car") != std::string::npos);
  CHECK(t.find("0.250") != std::string::npos);
  // Per class, Images counts the images with a label of it (not a dash).
  CHECK(t.find("person                 2       2") != std::string::npos);
  CHECK(t.find("car                    1       1") != std::string::npos);
  // One name and one precision per metric in every table; NaN is a dash, never "nan".
  m.distance.abs_err = 1.23456;
  m.distance.w_err = NAN;
  const std::string s = summary_table(m, {});
  for (const std::string& tbl : {s, class_table(m), epoch_header()}) {
    INFO(tbl);
    CHECK(tbl.find("Abs.Err(m)") != std::string::npos);
    CHECK(tbl.find("AbsErr") == std::string::npos);
    CHECK(tbl.find("nan") == std::string::npos);
  }
  CHECK(s.find("1.235") != std::string::npos);
  CHECK(epoch_row({{"metrics/abs_err", 1.23456}, {"metrics/w_err", 0.012345}}, "1/1").find("1.235") != std::string::npos);
  CHECK(epoch_row({{"metrics/abs_err", 1.23456}, {"metrics/w_err", 0.012345}}, "1/1").find("0.0123") != std::string::npos);
  CHECK(class_table(m).find("1.235") != std::string::npos);
}

TEST_CASE("per-class image counts: images with a label of the class", "[eval][metrics]") {
  DetectionEvaluator ev(3);
  ImageRecord a, b;
  a.truths = {{0, 0, 0, 10, 10, -1}, {0, 20, 0, 30, 10, -1}, {2, 50, 50, 60, 60, -1}};
  b.truths = {{0, 0, 0, 10, 10, -1}};
  ImageMatch none;
  ev.process(a, none);
  ev.process(b, none);
  Metrics m;
  ev.evaluate(m, {"a", "b", "c"});
  CHECK(m.per_class[0].n_images == 2);
  CHECK(m.per_class[1].n_images == 0);
  CHECK(m.per_class[2].n_images == 1);
}

TEST_CASE("histogram counts values into equal bins, the upper edge in the last", "[eval][plot]") {
  std::vector<double> c, k;
  histogram({0, 0.5, 1.0, 1.5, 2.0, 5.0, NAN}, 0, 2, 2, c, k);
  REQUIRE(c.size() == 2);
  CHECK(c[0] == Approx(0.5));
  CHECK(c[1] == Approx(1.5));
  CHECK(k[0] == 2);  // 0, 0.5
  CHECK(k[1] == 3);  // 1.0, 1.5, 2.0 (5.0 outside, NaN skipped)
}

TEST_CASE("a bar chart's automatic range keeps the tallest bar below the legend", "[eval][plot]") {
  // distance_bins.png: the far bins have the largest errors, right under the legend.
  const cv::Scalar abs_col(180, 119, 31, 0), cw_col(14, 127, 255, 0);
  PlotSeries abs{PlotKind::Bar, "Abs.Err (m)", {0, 1, 2, 3}, {1, 2, 4, 9}, abs_col, 2};
  PlotSeries cw{PlotKind::Bar, "conf-weighted Abs.Err (m)", {0, 1, 2, 3}, {1, 2, 3, 8.5}, cw_col, 2};
  PlotOptions o;
  o.title = "bins";
  o.x_labels = {"0-9", "9-18", "18-27", "27-36"};
  o.y_min = 0;
  const cv::Mat img = render_plot({abs, cw}, o);
  // The legend's frame (grey 160) bounds the box; bars under it would be
  // blended there, so look for the bar colours outside the box: a bar that
  // reached into the legend would show right under its bottom edge.
  cv::Rect frame;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x)
      if (img.at<cv::Vec3b>(y, x) == cv::Vec3b(160, 160, 160)) frame |= cv::Rect(x, y, 1, 1);
  const int frame_bottom = frame.y + frame.height - 1;
  int bar_top = img.rows;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      if ((p == cv::Vec3b(180, 119, 31) || p == cv::Vec3b(14, 127, 255)) && !frame.contains({x, y}))
        bar_top = std::min(bar_top, y);
    }
  REQUIRE(frame.area() > 0);
  CHECK(bar_top > frame_bottom + 3);
}
