#pragma once
// Import of PyTorch weights saved as a plain dict of tensors with the official
// YOLOv7 key names (`torch.save(dict(model.state_dict()), f)`, see
// scripts/convert_yolov7_weights.py), or our checkpoints. Head tensors are
// mapped row by row by meaning (box/obj, classes, extras), from the head
// layout the file records; nothing that does not fit is skipped silently: it
// is listed in the report.
//
//   auto rep = import_weights(*net, "yolov7-tiny.dict.pt");
//   spdlog::info("{}", rep.summary());
#include <map>
#include <string>
#include <vector>

#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/yolo.hpp"

namespace omnidist::model {

/// A detection head's rows per anchor: box 4, objectness 1, `nc` classes,
/// then `extras` more outputs (distance, ...). nc < 0: not known.
struct HeadLayout {
  int64_t nc = -1;
  int64_t extras = -1;  ///< < 0 with nc known: whatever rows follow the classes
  bool from_checkpoint = false;  ///< the file is an OmniDist checkpoint (a model this code trained)
  bool known() const { return nc >= 0; }
};

/// The key under which a plain dict records its head layout: an int64 tensor
/// [nc, extras]. Written by save_state_dict_file and by
/// scripts/convert_yolov7_weights.py; PyTorch's load_state_dict(strict=True)
/// wants it popped first.
inline constexpr const char* kHeadLayoutKey = "omnidist.head_layout";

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
  /// Per partially loaded key: true where the file set the element (the shared head rows).
  std::map<std::string, torch::Tensor> partial_masks;
  bool from_checkpoint = false;  ///< read from an OmniDist checkpoint (HeadLayout::from_checkpoint)
  /// One line of counts, then one line per missing / unexpected / mismatched key.
  std::string summary() const;
  /// Every model tensor got its value from the file (fully or by shared rows).
  bool complete() const { return missing.empty() && mismatched.empty(); }
};

/// Reads a file written by torch.save / torch::pickle_save: a plain dict of
/// tensors, or our checkpoint (its EMA state when present, else its model).
/// `layout` (optional) gets the head layout the file records: a dict's
/// kHeadLayoutKey (removed from the returned dict), a checkpoint's model.nc.
StateDict read_state_dict_file(const std::string& path, HeadLayout* layout = nullptr);
/// Writes `sd` as a plain dict (torch::pickle_save), atomically, recording
/// `layout` under kHeadLayoutKey when it is known.
void save_state_dict_file(const std::string& path, const StateDict& sd, const HeadLayout& layout = {});
/// The head layout of `model` (what save_state_dict_file should record).
HeadLayout head_layout(const YoloImpl& model);

/// Copies `sd` into `model` by key. Detection-head rows are mapped by meaning
/// (box 4, obj 1, classes nc, extras) from `file`, the layout the file's head
/// was built with. Another class count leaves the head at init and is named in
/// `class_count_change`; extras the file lacks stay at init (partially_loaded).
/// An unknown layout is refused (omnidist::Error) whenever the head could be
/// copied: 5 + nc + E rows per anchor read the same for every split of nc + E
/// (a 2-class distance head is a 3-class official head), so only the file's
/// class count can tell; a head with fewer rows than 5 + the model's nc is
/// another class count under any reading and is left at init.
ImportReport import_state_dict(YoloImpl& model, const StateDict& sd, const HeadLayout& file = {});
/// read_state_dict_file + import_state_dict. `weights_nc` >= 0 gives the class
/// count of a file that does not record it (config model.weights_nc); a file
/// that records another one is an error naming both.
ImportReport import_weights(YoloImpl& model, const std::string& path, int64_t weights_nc = -1);

/// A single tensor saved by Python's torch.save(t, f) or torch::pickle_save.
torch::Tensor load_tensor_file(const std::string& path);
/// Writes `t` with torch::pickle_save (Python reads it with torch.load), atomically.
void save_tensor_file(const std::string& path, const torch::Tensor& t);

}  // namespace omnidist::model
