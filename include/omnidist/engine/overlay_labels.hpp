#pragma once
// Boxes with readable labels on an image, for the overlays of `detect` and
// `track`: each label is white (or black, on a light colour) text on a filled
// box of its colour, above its box where there is room (else just inside
// it), moved past the labels placed before it so that no two overlap where the
// image leaves room, and kept inside the image.
//
//   std::vector<BoxLabel> ls{{{x1, y1, x2, y2}, "person 0.91 5.2 +/- 0.6 m", colour}};
//   draw_box_labels(img, ls);
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace omnidist::engine {

/// The one spelling of ± in labels, on overlays and on the terminal alike:
/// OpenCV's Hershey fonts are ASCII only.
inline constexpr const char* kPlusMinus = "+/-";

/// `text` with every '±' (UTF-8) written kPlusMinus.
std::string ascii_plus_minus(std::string text);

struct BoxLabel {
  cv::Rect2d box;  ///< the object's box in image pixels (x, y, width, height)
  std::string text;
  cv::Scalar colour;
};

/// Where the labels of `boxes` go (text sizes in pixels, in drawing order:
/// earlier labels keep their place): rectangles inside `image`, not
/// overlapping one another while a free place exists above, inside or below
/// the box or further down beside it.
std::vector<cv::Rect> place_labels(const cv::Size& image, const std::vector<cv::Rect2d>& boxes,
                                   const std::vector<cv::Size>& text_sizes);

/// Draws each box and its label (the scale follows the image width).
void draw_box_labels(cv::Mat& img, const std::vector<BoxLabel>& labels, int box_thickness = 0);

}  // namespace omnidist::engine
