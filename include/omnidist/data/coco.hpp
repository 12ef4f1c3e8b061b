#pragma once
// COCO-style JSON import (LOAF and similar). Per annotation:
//   rotated_box [cx, cy, w, h, angle_deg] (LOAF) → the axis-aligned box of the
//     rotated rectangle, the angle kept in Object::angle and the rectangle's
//     four corners as the polygon; corner k = c + R(angle)·(±w/2, ±h/2) with
//     x' = cx + cos·dx + sin·dy, y' = cy − sin·dx + cos·dy (counter-clockwise
//     on screen for a positive angle, LOAF's convention);
//   else bbox [x, y, w, h];
//   segmentation (polygon form, largest part) → the polygon when present;
//   `distance` (metres; key configurable) when present, else -1.
// Images may carry `camera_height` and `condition`. iscrowd annotations are
// skipped. Category ids map to 0..nc-1 in increasing id order.
#include <map>
#include <string>
#include <vector>

#include "omnidist/data/dataset_config.hpp"
#include "omnidist/data/diagnostics.hpp"
#include "omnidist/data/sample.hpp"

namespace omnidist::data {

struct CocoOptions {
  std::string distance_key = "distance";
  bool use_rotated = true;    ///< rotated_box wins over bbox when present
  bool keep_polygons = true;  ///< segmentation / rotated rectangle as polygon
};

struct CocoImage {
  Sample sample;  ///< path (resolved against the image folder), stem, objects; no pixels
  cv::Size size;  ///< from the JSON's width/height
};

struct CocoSet {
  std::vector<std::string> names;
  std::vector<CocoImage> images;  ///< in the JSON's order
  size_t skipped_crowd = 0;
};

/// Parse an annotation file. Problems with single annotations (missing or
/// malformed boxes, unknown image or category, negative distance) are recorded
/// in `diag` and the annotation's image is marked bad and left out (throws
/// without diag). `image_dir` is where the file_names resolve.
CocoSet read_coco(const std::string& json_path, const std::string& image_dir,
                  const CocoOptions& opt = {}, Diagnostics* diag = nullptr);
CocoSet parse_coco(const std::string& json_text, const std::string& file,
                   const std::string& image_dir, const CocoOptions& opt = {},
                   Diagnostics* diag = nullptr);

/// Axis-aligned box and corners of a rotated rectangle (LOAF convention above).
cv::Rect2f rotated_box_bounds(float cx, float cy, float w, float h, float angle_deg,
                              std::vector<cv::Point2f>* corners = nullptr);

struct CocoSplit {
  std::string json;       ///< annotation file
  std::string image_dir;  ///< folder the file_names resolve against
};

/// Import splits into a dataset folder `out` (images copied, labels/polygons/
/// meta/dataset.yaml written). `base` supplies d_max, projection, calibration,
/// info; names come from the JSON (all splits must agree). Returns the config.
DatasetConfig import_coco(const std::map<std::string, CocoSplit>& splits, const std::string& out,
                          DatasetConfig base, const CocoOptions& opt = {},
                          Diagnostics* diag = nullptr);

}  // namespace omnidist::data
