#pragma once
// Import of PyTorch weights saved as a plain dict of tensors with the official
// YOLOv7 key names (`torch.save(dict(model.state_dict()), f)`, see
// scripts/convert_yolov7_weights.py). Head tensors that differ only by our
// extra output rows take the official rows they share; nothing that does not
// fit is skipped silently: it is listed in the report.
//
//   auto rep = import_weights(*net, "yolov7-tiny.dict.pt");
//   spdlog::info("{}", rep.summary());
#include <string>
#include <vector>

#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/yolo.hpp"

namespace omnidist::model {

struct ShapeMismatch {
  std::string key;
  std::vector<int64_t> ours, theirs;
};

struct ImportReport {
  std::vector<std::string> loaded;            ///< copied whole
  std::vector<std::string> partially_loaded;  ///< head rows shared with the file copied, extras left at init
  std::vector<std::string> missing;           ///< in the model, not in the file (left at init)
  std::vector<std::string> unexpected;        ///< in the file, not in the model
  std::vector<ShapeMismatch> mismatched;      ///< same key, incompatible shapes (left at init)
  /// One line of counts, then one line per missing / unexpected / mismatched key.
  std::string summary() const;
  /// Every model tensor got its value from the file (fully or by shared rows).
  bool complete() const { return missing.empty() && mismatched.empty(); }
};

/// Reads a file written by torch.save / torch::pickle_save: a plain dict of
/// tensors, or our checkpoint (its EMA state when present, else its model).
StateDict read_state_dict_file(const std::string& path);
/// Writes `sd` as a plain dict (torch::pickle_save), atomically.
void save_state_dict_file(const std::string& path, const StateDict& sd);

/// Copies `sd` into `model` by key (see the header comment for the head rule).
ImportReport import_state_dict(YoloImpl& model, const StateDict& sd);
ImportReport import_weights(YoloImpl& model, const std::string& path);

/// A single tensor saved by Python's torch.save(t, f) or torch::pickle_save.
torch::Tensor load_tensor_file(const std::string& path);
/// Writes `t` with torch::pickle_save (Python reads it with torch.load), atomically.
void save_tensor_file(const std::string& path, const torch::Tensor& t);

}  // namespace omnidist::model
