#pragma once
// dataset.yaml: what a dataset folder holds (docs/architecture.md "Contracts", docs/datasets.md).
//
//   names: [person]              # class names; `nc`, when present, must match
//   train: images/train          # split -> image folder (or a .txt list of images),
//   val: images/val              #   relative to `path` or to the yaml's folder
//   test: images/test            # optional
//   d_max: 36                    # metres, > 0: distance normalisation range
//   projection: fisheye          # fisheye | equirect
//   calibration: calibration.yaml   # optional, relative like the splits
//   distance: ground             # ground | slant
//   meta: meta                   # folder of <split>.csv (image,camera_height,condition)
//   info: {preset: loaf, seed: 0}   # free-form strings, kept on round trip
//
// Unknown keys are errors (naming the key); `path`, `nc` and `download`
// (YOLOv7's dataset files) are accepted.
#include <map>
#include <string>
#include <vector>

namespace omnidist::data {

struct DatasetConfig {
  std::string root;  ///< folder the relative paths resolve against (not written)
  std::vector<std::string> names;
  std::map<std::string, std::string> splits;  ///< "train" -> "images/train"
  float d_max = 0;
  std::string projection = "fisheye";
  std::string calibration;  ///< relative path; empty = none
  std::string distance = "ground";
  std::string meta = "meta";
  std::map<std::string, std::string> info;

  int nc() const { return int(names.size()); }
  bool equirect() const { return projection == "equirect"; }
  /// `rel` resolved against `root` (absolute paths pass through).
  std::string resolve(const std::string& rel) const;
  /// Image folder (or list file) of a split; ConfigError naming the split if absent.
  std::string split_path(const std::string& split) const;
  /// Calibration file path, empty when the dataset has none.
  std::string calibration_path() const;
};

/// Read dataset.yaml; `path` may also be the dataset folder. ConfigError on
/// missing or invalid keys (the message names the key and the file).
DatasetConfig read_dataset_config(const std::string& path);
/// Parse YAML text; `root` becomes cfg.root unless the text sets `path`.
DatasetConfig parse_dataset_config(const std::string& yaml_text, const std::string& root,
                                   const std::string& file = "dataset.yaml");
std::string format_dataset_config(const DatasetConfig& cfg);
/// Write atomically to `path` (usually <root>/dataset.yaml).
void write_dataset_config(const std::string& path, const DatasetConfig& cfg);

}  // namespace omnidist::data
