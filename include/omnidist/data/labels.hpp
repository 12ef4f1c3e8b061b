#pragma once
// Label and polygon files of the dataset folder (docs/architecture.md "Contracts").
//
//   labels/<split>/<stem>.txt    one object a line: `class cx cy w h distance`
//                                box normalised to [0,1], distance metres, -1 unknown
//                                (a missing 6th column reads as -1; a missing file = no objects)
//   polygons/<split>/<stem>.txt  optional, one line per object in the same order:
//                                `x1 y1 x2 y2 ...` normalised; an empty line = no polygon
//
// Readers take the image size to turn normalised values into pixels.
// Error handling: with `diag == nullptr` the first problem throws
// InputError(file, line, ...); with a Diagnostics every problem of the file is
// recorded and the result is std::nullopt (the caller skips the sample).
// Problems: unparsable or wrong column count, class < 0, w/h <= 0, box outside
// the image by more than `kBoxTolerance` (smaller excursions are clipped),
// distance < 0 other than -1 or beyond `kMaxDistance`, non-finite numbers or
// numbers beyond float32, more than `kMaxObjects` lines. With a Diagnostics
// each message ends "(image skipped)": the sample is left out whole.
#include <optional>
#include <string>
#include <vector>

#include "omnidist/data/diagnostics.hpp"
#include "omnidist/data/sample.hpp"

namespace omnidist::data {

/// How far (normalised) a box edge may leave [0,1] before it is an error.
constexpr float kBoxTolerance = 0.01f;
/// The largest class id a label may carry (ids are stored as int).
constexpr int kMaxClassId = 1000000;
/// The largest distance (m) a label may carry: beyond it a value is a unit or
/// typing error (3.4e38 would make every distance error meaningless).
constexpr double kMaxDistance = 1e5;
/// The most lines a label or polygon file may have (objects of one image):
/// a million-line file would cost gigabytes in targets and matching.
constexpr long kMaxObjects = 10000;

/// Parse label text (the file's content). `file` names it in messages.
/// `num_classes` > 0 also makes a class id >= num_classes a problem.
std::optional<std::vector<Object>> parse_labels(const std::string& text, const std::string& file,
                                                cv::Size image_size, Diagnostics* diag = nullptr,
                                                int num_classes = 0);
/// Read a label file; a missing file gives an empty list (background image).
std::optional<std::vector<Object>> read_labels(const std::string& path, cv::Size image_size,
                                               Diagnostics* diag = nullptr, int num_classes = 0);
/// Label text for `objects` (boxes in pixels of an image of `image_size`).
std::string format_labels(const std::vector<Object>& objects, cv::Size image_size);
/// Write atomically, creating parent folders.
void write_labels(const std::string& path, const std::vector<Object>& objects, cv::Size image_size);

/// Parse polygon text into `objects[i].polygon` (line i). More lines than
/// objects is a problem; fewer leaves the rest without polygons. Returns false
/// (and records/throws) on a malformed file; objects are then left unchanged.
bool parse_polygons(const std::string& text, const std::string& file, cv::Size image_size,
                    std::vector<Object>& objects, Diagnostics* diag = nullptr);
/// Read a polygon file if it exists (a missing file is fine: returns true).
bool read_polygons(const std::string& path, cv::Size image_size, std::vector<Object>& objects,
                   Diagnostics* diag = nullptr);
std::string format_polygons(const std::vector<Object>& objects, cv::Size image_size);
void write_polygons(const std::string& path, const std::vector<Object>& objects, cv::Size image_size);

/// Bounding box of a polygon (pixels).
cv::Rect2f polygon_bounds(const std::vector<cv::Point2f>& polygon);

}  // namespace omnidist::data
