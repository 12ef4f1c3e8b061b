#pragma once
// External predictions (docs/architecture.md "Contracts"): JSON lines, one
// detection a line,
//   {"image": "<stem>", "class": 0, "score": 0.91, "bbox": [x1, y1, x2, y2], "distance": 12.3}
// bbox in pixels of the original image; "distance" (metres) may be absent or
// null (the detection then has no estimate); extra keys are ignored; blank
// lines are skipped. "image" may also be a file name (folders and extension
// are then dropped). Any bad line throws InputError(file, line, ...): not
// JSON (NaN/Infinity included), a missing or mistyped key, an image not in
// the split, a class outside [0, nc), a non-finite or negative number, or a
// box with x2 < x1 or y2 < y1.
#include <map>
#include <set>
#include <string>
#include <vector>

#include "omnidist/eval/detection.hpp"

namespace omnidist::eval {

using PredictionMap = std::map<std::string, std::vector<Detection>>;  ///< stem → detections

/// Parse the text of a predictions file. `images`: stems of the split (empty
/// set = accept any); `nc` > 0 checks class ids.
PredictionMap parse_predictions(const std::string& text, const std::string& file, const std::set<std::string>& images,
                                int nc);
PredictionMap read_predictions(const std::string& path, const std::set<std::string>& images, int nc);

/// One line of the format (no newline); the distance is left out when < 0.
std::string format_prediction(const std::string& image, const Detection& d);
/// The same line with the class name and, for a video frame, its index
/// (`detect`'s detections.jsonl; read_predictions ignores both).
std::string format_prediction(const std::string& image, const Detection& d, const std::string& name, long frame);

}  // namespace omnidist::eval
