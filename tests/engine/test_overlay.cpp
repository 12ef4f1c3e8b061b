// What a person looks at: overlay labels (filled, not overlapping, inside the
// image, one spelling of ±), the overlay video's codec, plot legends off the
// curves, and temporary checkpoint copies a kill left behind.
#include "catch_torch.hpp"

#include <fmt/format.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "omnidist/engine/overlay_labels.hpp"
#include "omnidist/engine/overlay_video.hpp"
#include "omnidist/engine/results_plot.hpp"
#include "omnidist/engine/run_checkpoint.hpp"
#include "omnidist/eval/plot.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace omnidist;

TEST_CASE("overlay labels: inside the image, never on top of one another where there is room", "[engine][overlay]") {
  const cv::Size image(200, 120);
  const cv::Size text(80, 14);
  // Two boxes at the same place (the labels would coincide), one at the top
  // edge (no room above), one at the right edge (the label would be cut).
  const std::vector<cv::Rect2d> boxes{{20, 50, 60, 40}, {22, 52, 60, 40}, {100, 0, 40, 30}, {180, 60, 20, 30}};
  const auto at = engine::place_labels(image, boxes, {text, text, text, text});
  REQUIRE(at.size() == 4);
  const cv::Rect inside(0, 0, image.width, image.height);
  for (std::size_t i = 0; i < at.size(); ++i) {
    INFO("label " << i << " at " << at[i]);
    CHECK((at[i] & inside) == at[i]);
    CHECK(at[i].size() == text);
    for (std::size_t j = 0; j < i; ++j) CHECK((at[i] & at[j]).area() == 0);
  }
  CHECK(at[0] == cv::Rect(20, 36, 80, 14));  // the first: just above its box
  CHECK(at[2].y == 0);                       // top edge: inside its box
  CHECK(at[3].x + at[3].width == 200);       // right edge: moved left, whole
}

TEST_CASE("overlay labels: one ASCII spelling of ±, on a filled background", "[engine][overlay]") {
  CHECK(engine::ascii_plus_minus("5.2 \u00b1 0.6 m, 3.0\u00b10.1") == "5.2 +/- 0.6 m, 3.0+/-0.1");
  CHECK(std::string(engine::kPlusMinus) == "+/-");
  cv::Mat img(120, 200, CV_8UC3, cv::Scalar(0, 0, 0));
  const cv::Scalar red(0, 0, 255);
  engine::draw_box_labels(img, {{cv::Rect2d(40, 60, 80, 40), "person 0.91 5.2 \u00b1 0.6 m", red}});
  // The label's background, above the box: the label colour where the text is not.
  const cv::Mat above = img(cv::Rect(40, 44, 60, 14));
  cv::Mat is_red;
  cv::inRange(above, red, red, is_red);
  CHECK(cv::countNonZero(is_red) > above.total() / 2);
}

TEST_CASE("the overlay video: H.264 where this OpenCV build writes it, and it says which", "[engine][overlay]") {
  const auto dir = test::temp_dir("overlay_video_codec");
  for (const cv::Size size : {cv::Size(64, 48), cv::Size(63, 47)}) {
    const std::string path = (dir / ("v" + std::to_string(size.width) + ".mp4")).string();
    engine::OverlayVideo v(path, 10);
    for (int k = 0; k < 3; ++k) v.write(cv::Mat(size, CV_8UC3, cv::Scalar(10 * k, 80, 160)));
    REQUIRE(v.finish());
    INFO(size << ": " << v.codec());
    cv::VideoCapture back(path);
    REQUIRE(back.isOpened());
    const int fourcc = static_cast<int>(back.get(cv::CAP_PROP_FOURCC));
    std::string tag(4, ' ');
    for (int i = 0; i < 4; ++i) tag[std::size_t(i)] = char(std::tolower((fourcc >> (8 * i)) & 0xff));
    INFO("read back as " << tag);
    if (v.codec().rfind("H.264", 0) == 0) {
      CHECK((tag == "avc1" || tag == "h264"));
    } else {
      CHECK(v.codec() == "MPEG-4 Part 2 (mp4v)");
      CHECK(tag == "mp4v");
    }
    if (size.width % 2) CHECK(v.codec() == "MPEG-4 Part 2 (mp4v)");  // H.264 4:2:0 needs even sizes
  }
}

TEST_CASE("a plot's legend goes to a corner the curves leave free", "[engine][overlay][plot]") {
  // Pixels of the curve's own colour (not blended under a legend box) in a corner region.
  auto curve_pixels = [](const cv::Mat& img, const cv::Rect& r) {
    const cv::Scalar c = eval::palette_color(0);
    cv::Mat hit;
    cv::inRange(img(r), c, c, hit);
    return cv::countNonZero(hit);
  };
  eval::PlotOptions o;  // 800 x 600, no title: the plot area is (90, 20) to (775, 535)
  const cv::Rect top_right(640, 28, 127, 40), top_left(98, 28, 127, 40);
  eval::PlotSeries rising;
  rising.label = "box loss";
  rising.thickness = 6;
  for (int i = 0; i <= 20; ++i) rising.x.push_back(i), rising.y.push_back(i);  // through the top-right corner
  eval::PlotSeries falling = rising;
  std::reverse(falling.y.begin(), falling.y.end());  // through the top-left corner
  const cv::Mat up = eval::render_plot({rising}, o), down = eval::render_plot({falling}, o);
  CHECK(curve_pixels(up, top_right) > 100);   // the legend went elsewhere: the curve shows whole
  CHECK(curve_pixels(down, top_left) > 100);
}

TEST_CASE("a temporary checkpoint copy of a process that is gone is removed, a live one's kept", "[engine][overlay]") {
  const auto dir = test::temp_dir("dead_temp_copies");
  const fs::path ckpt = dir / "best.ckpt";
  test::write_text(ckpt, "x");
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  int status = 0;
  ::waitpid(child, &status, 0);  // gone now
  const fs::path dead = dir / ("best.ckpt.tmp." + std::to_string(child));
  const fs::path live = dir / ("best.ckpt.tmp." + std::to_string(::getpid()));
  const fs::path other = dir / ("last.ckpt.tmp." + std::to_string(child));
  for (const auto& p : {dead, live, other}) test::write_text(p, "partial");
  CHECK(engine::remove_dead_temp_copies(ckpt.string()) == 1);
  CHECK_FALSE(fs::exists(dead));
  CHECK(fs::exists(live));   // a rewrite in progress
  CHECK(fs::exists(other));  // another file's
  CHECK(fs::exists(ckpt));
}

TEST_CASE("results.png: the legend covers none of the curves, a flat box loss at the top included",
          "[engine][overlay][plot]") {
  const auto dir = test::temp_dir("results_png_legend");
  std::string csv = "epoch,train/box,train/obj,train/cls,train/dist,train/height\n";
  for (int e = 1; e <= 10; ++e)  // the box loss stays near its maximum the whole run
    csv += fmt::format("{},{},{},{},{},{}\n", e, 0.042 - 0.0001 * (e % 3), 0.001 + 0.0001 * e, 0.0, 0.014 - 0.0002 * e, 0.0);
  test::write_text(dir / "results.csv", csv);
  REQUIRE(engine::plot_results((dir / "results.csv").string(), (dir / "results.png").string()));
  const cv::Mat img = cv::imread((dir / "results.png").string());
  REQUIRE(!img.empty());
  const cv::Mat tile = img(cv::Rect(0, 0, img.cols / 4, img.rows / 2));  // "Training loss"
  // The legend box: the rows and columns of its grey (160) frame, long runs of that grey.
  cv::Mat frame;
  cv::inRange(tile, cv::Scalar(160, 160, 160), cv::Scalar(160, 160, 160), frame);
  int top = -1, bottom = -1, left = -1, right = -1;
  for (int y = 0; y < frame.rows; ++y)
    if (cv::countNonZero(frame.row(y)) > 60) (top < 0 ? top : bottom) = y;
  for (int x = 0; x < frame.cols; ++x)
    if (cv::countNonZero(frame.col(x)) > 40) (left < 0 ? left : right) = x;
  REQUIRE(top >= 0);
  REQUIRE(bottom > top);
  REQUIRE(left >= 0);
  REQUIRE(right > left);
  const cv::Rect legend(left, top, right - left + 1, bottom - top + 1);
  // The box-loss curve (palette colour 0; the legend's sample line has it too) runs, visible, from the
  // first epoch to the last, as far as the distance curve (colour 3) that no legend covers.
  auto extent = [&](int k) {
    const cv::Scalar c = eval::palette_color(k);
    cv::Mat curve;
    cv::inRange(tile, c, c, curve);
    curve(legend).setTo(0);
    std::vector<cv::Point> cp;
    cv::findNonZero(curve, cp);
    return cp.empty() ? cv::Rect() : cv::boundingRect(cp);
  };
  const cv::Rect box = extent(0), dist = extent(3);
  INFO("legend " << legend << ", box curve " << box << ", distance curve " << dist);
  REQUIRE(dist.width > 200);
  CHECK(std::abs(box.x - dist.x) <= 3);
  CHECK(std::abs((box.x + box.width) - (dist.x + dist.width)) <= 3);
  CHECK((box & legend).area() == 0);
}
