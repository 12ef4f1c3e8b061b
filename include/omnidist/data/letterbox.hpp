#pragma once
// YOLOv7 letterbox: resize keeping the aspect ratio, pad with grey 114 to the
// target (or, with `minimal`, only to a multiple of the stride), half the
// padding on each side. Pixel convention: continuous coordinates, the image
// spans [0, W] x [0, H] (geometry/box.hpp), so a point maps as
// x' = x * scale_x + pad_x.
#include <opencv2/core.hpp>
#include <vector>

#include "omnidist/data/sample.hpp"

namespace omnidist::data {

struct LetterboxInfo {
  cv::Size original;        ///< size before
  cv::Size resized;         ///< size of the image content after resizing
  cv::Size output;          ///< size after padding
  float scale_x = 1, scale_y = 1;  ///< resized / original per axis
  float pad_x = 0, pad_y = 0;      ///< left / top padding in pixels

  cv::Point2f forward(cv::Point2f p) const { return {p.x * scale_x + pad_x, p.y * scale_y + pad_y}; }
  cv::Point2f backward(cv::Point2f p) const {
    return {(p.x - pad_x) / scale_x, (p.y - pad_y) / scale_y};
  }
  cv::Rect2f forward(const cv::Rect2f& r) const;
  cv::Rect2f backward(const cv::Rect2f& r) const;
};

struct LetterboxOptions {
  cv::Size target{640, 640};
  int stride = 32;
  bool minimal = false;  ///< pad only to a stride multiple (rectangular inference)
  bool scaleup = true;   ///< allow enlarging (YOLOv7 disables it for validation)
  int fill = 114;
};

/// Letterbox an image; `info` (optional) receives the geometry.
cv::Mat letterbox(const cv::Mat& image, const LetterboxOptions& opt, LetterboxInfo* info = nullptr);
/// Geometry only (no pixels touched).
LetterboxInfo letterbox_geometry(cv::Size original, const LetterboxOptions& opt);
/// Apply `info` to boxes and polygons of objects (pixels before → pixels after).
void letterbox_objects(std::vector<Object>& objects, const LetterboxInfo& info);
/// Compose: first `a` then `b` (b.original must be a.output).
LetterboxInfo compose(const LetterboxInfo& a, const LetterboxInfo& b);

}  // namespace omnidist::data
