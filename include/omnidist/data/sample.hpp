#pragma once
// One image and its objects as the data layer passes them around. Boxes and
// polygons are in pixels of `image` (after loading: of the original image;
// after a transform: of the transformed image). Files store them normalised.
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace omnidist::data {

/// Distance value meaning "unknown" (masked out of the distance loss).
constexpr float kUnknownDistance = -1.0f;

struct Object {
  int cls = 0;
  cv::Rect2f box;                    ///< pixels: x, y (top-left), w, h
  float distance = kUnknownDistance;  ///< metres, -1 unknown
  std::vector<cv::Point2f> polygon;  ///< pixels, optional silhouette (empty = none)
  float angle = 0;  ///< rotated_box angle in degrees (LOAF convention) when imported, else 0

  bool has_distance() const { return distance >= 0; }
};

struct Sample {
  std::string path;  ///< image file
  std::string stem;  ///< file name without extension, the key of labels/meta
  cv::Mat image;     ///< BGR uint8 (empty until decoded)
  std::vector<Object> objects;
  float camera_height = -1;  ///< metres, -1 unknown
  std::string condition;     ///< e.g. "steady", "dynamic"; empty unknown
};

}  // namespace omnidist::data
