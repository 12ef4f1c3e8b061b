#include "omnidist/engine/overlay_labels.hpp"

#include <algorithm>
#include <opencv2/imgproc.hpp>

namespace omnidist::engine {

namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr int kPad = 2;  // pixels of background around the text

bool overlaps(const cv::Rect& r, const std::vector<cv::Rect>& placed) {
  for (const auto& p : placed)
    if ((r & p).area() > 0) return true;
  return false;
}

cv::Rect clamp_into(cv::Rect r, const cv::Size& image) {
  r.x = std::clamp(r.x, 0, std::max(0, image.width - r.width));
  r.y = std::clamp(r.y, 0, std::max(0, image.height - r.height));
  return r;
}

// Light colours get black text, dark ones white (ITU-R BT.601 luma of the BGR colour).
cv::Scalar text_colour(const cv::Scalar& bg) {
  const double luma = 0.114 * bg[0] + 0.587 * bg[1] + 0.299 * bg[2];
  return luma > 150 ? cv::Scalar(0, 0, 0) : cv::Scalar(255, 255, 255);
}

}  // namespace

std::string ascii_plus_minus(std::string text) {
  static const std::string pm = "\u00b1";
  for (auto at = text.find(pm); at != std::string::npos; at = text.find(pm, at + 1))
    text.replace(at, pm.size(), kPlusMinus);
  return text;
}

std::vector<cv::Rect> place_labels(const cv::Size& image, const std::vector<cv::Rect2d>& boxes,
                                   const std::vector<cv::Size>& text_sizes) {
  std::vector<cv::Rect> placed;
  for (std::size_t i = 0; i < boxes.size() && i < text_sizes.size(); ++i) {
    const cv::Size s = text_sizes[i];
    const int x = cvRound(boxes[i].x), top = cvRound(boxes[i].y), bottom = cvRound(boxes[i].y + boxes[i].height);
    // Above the box, just inside its top edge, below it; then further down in steps of one label.
    std::vector<cv::Rect> tries{{x, top - s.height, s.width, s.height}, {x, top, s.width, s.height},
                                {x, bottom, s.width, s.height}};
    for (int y = top + s.height; y + s.height <= image.height; y += s.height) tries.push_back({x, y, s.width, s.height});
    cv::Rect chosen = clamp_into(tries.front(), image);
    for (const auto& t : tries) {
      const cv::Rect c = clamp_into(t, image);
      if (!overlaps(c, placed)) {
        chosen = c;
        break;
      }
    }
    placed.push_back(chosen);
  }
  return placed;
}

void draw_box_labels(cv::Mat& img, const std::vector<BoxLabel>& labels, int box_thickness) {
  const double scale = std::max(0.35, img.cols / 1400.0);
  const int thick = box_thickness > 0 ? box_thickness : std::max(1, img.cols / 600);
  std::vector<cv::Rect2d> boxes;
  std::vector<cv::Size> sizes;
  std::vector<std::string> texts;
  std::vector<int> bases;
  for (const auto& l : labels) {
    texts.push_back(ascii_plus_minus(l.text));
    int base = 0;
    const cv::Size t = cv::getTextSize(texts.back(), kFont, scale, 1, &base);
    bases.push_back(base);
    sizes.emplace_back(t.width + 2 * kPad, t.height + base + 2 * kPad);
    boxes.push_back(l.box);
  }
  for (const auto& l : labels)
    cv::rectangle(img, cv::Point(cvRound(l.box.x), cvRound(l.box.y)),
                  cv::Point(cvRound(l.box.x + l.box.width), cvRound(l.box.y + l.box.height)), l.colour, thick,
                  cv::LINE_AA);
  const std::vector<cv::Rect> at = place_labels(img.size(), boxes, sizes);
  for (std::size_t i = 0; i < at.size(); ++i) {
    cv::rectangle(img, at[i], labels[i].colour, cv::FILLED);
    cv::putText(img, texts[i], cv::Point(at[i].x + kPad, at[i].y + at[i].height - kPad - bases[i]), kFont, scale,
                text_colour(labels[i].colour), 1, cv::LINE_AA);
  }
}

}  // namespace omnidist::engine
