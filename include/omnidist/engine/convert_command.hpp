#pragma once
// `omnidist convert`: a fisheye dataset's equirectangular twin, and imports
// of annotation formats into a dataset folder through the registry of
// dataset formats (one row per format: its --from name, its importer).
//
//   ImportRequest r;  r.dst = "datasets/loaf";  r.base.d_max = 40;
//   r.splits["train"] = {"ann/train.json", "images/train"};
//   import_dataset("coco", r, &diag);
#include <map>
#include <string>
#include <vector>

#include "omnidist/data/convert.hpp"
#include "omnidist/data/dataset_config.hpp"
#include "omnidist/data/diagnostics.hpp"

namespace omnidist::engine {

/// What an import reads and writes; a format uses what applies to it.
struct ImportRequest {
  struct Split {
    std::string annotations;  ///< the split's annotation file
    std::string images;       ///< the folder its image names resolve against
  };
  std::string dst;                      ///< the dataset folder written
  std::map<std::string, Split> splits;  ///< train / val / test
  data::DatasetConfig base;             ///< d_max (required, metres), projection
  std::string calibration;              ///< calibration.yaml copied into dst ("": none)
  std::string distance_key = "distance";  ///< the annotation key holding the distance
};

/// A row of the registry of dataset formats. To add one: its parser in
/// src/data/ (as data/coco.hpp), its importer and row in
/// src/engine/convert_command.cpp; `omnidist convert --help` lists it.
struct DatasetFormat {
  const char* name;         ///< --from NAME
  const char* description;
  data::DatasetConfig (*import)(const ImportRequest& r, data::Diagnostics* diag);
};
const std::vector<DatasetFormat>& dataset_formats();

/// `r` imported by the format named `format` (an Error naming --from and the
/// formats for another name): d_max checked, the calibration copied, the
/// annotations parsed and the dataset written; skipped samples in `diag`.
data::DatasetConfig import_dataset(const std::string& format, const ImportRequest& r, data::Diagnostics* diag);

/// --to equirect (data/convert.hpp).
data::DatasetConfig convert_to_equirect(const std::string& src, const std::string& dst,
                                        const data::EquirectConvertOptions& o, data::Diagnostics* diag);

}  // namespace omnidist::engine
