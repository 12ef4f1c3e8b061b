#pragma once
// Import of PyTorch weights saved as a plain dict of tensors with the official
// YOLOv7 key names (`torch.save(dict(model.state_dict()), f)`, see
// scripts/convert_yolov7_weights.py), or our checkpoints. Head tensors are
// mapped row by row by meaning (box/obj, classes, extras); nothing that does
// not fit is skipped silently: it is listed in the report.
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
  std::string class_count_change;             ///< non-empty: the file's head has another class count
  /// One line of counts, then one line per missing / unexpected / mismatched key.
  std::string summary() const;
  /// Every model tensor got its value from the file (fully or by shared rows).
  bool complete() const { return missing.empty() && mismatched.empty(); }
};

/// Reads a file written by torch.save / torch::pickle_save: a plain dict of
/// tensors, or our checkpoint (its EMA state when present, else its model).
/// `file_nc` (optional) gets the class count the file's head was built for
/// when it says so (our checkpoints), else -1.
StateDict read_state_dict_file(const std::string& path, int* file_nc = nullptr);
/// Writes `sd` as a plain dict (torch::pickle_save), atomically.
void save_state_dict_file(const std::string& path, const StateDict& sd);

/// Copies `sd` into `model` by key. Detection-head rows are mapped by meaning
/// (box 4, obj 1, classes nc, extras): `file_nc` is the class count the file's
/// head was built for (-1: an official dict, 5 + nc rows, no extras). Another
/// class count leaves the head at init and is named in `class_count_change`;
/// extras the file lacks stay at init (partially_loaded).
ImportReport import_state_dict(YoloImpl& model, const StateDict& sd, int file_nc = -1);
ImportReport import_weights(YoloImpl& model, const std::string& path);

/// A single tensor saved by Python's torch.save(t, f) or torch::pickle_save.
torch::Tensor load_tensor_file(const std::string& path);
/// Writes `t` with torch::pickle_save (Python reads it with torch.load), atomically.
void save_tensor_file(const std::string& path, const torch::Tensor& t);

}  // namespace omnidist::model
