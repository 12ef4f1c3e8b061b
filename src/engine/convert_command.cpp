#include "omnidist/engine/convert_command.hpp"

#include <filesystem>

#include "omnidist/core/error.hpp"
#include "omnidist/data/coco.hpp"

namespace omnidist::engine {

namespace fs = std::filesystem;

namespace {

data::DatasetConfig import_coco(const ImportRequest& r, data::Diagnostics* diag) {
  std::map<std::string, data::CocoSplit> splits;
  for (const auto& [name, s] : r.splits) splits[name] = {s.annotations, s.images};
  data::DatasetConfig base = r.base;
  if (!r.calibration.empty()) base.calibration = "calibration.yaml";
  data::CocoOptions co;
  co.distance_key = r.distance_key;
  return data::import_coco(splits, r.dst, base, co, diag);
}

}  // namespace

const std::vector<DatasetFormat>& dataset_formats() {
  static const std::vector<DatasetFormat> t = {
      {"coco", "COCO-style JSON (LOAF's rotated_box), one annotation file per split", import_coco},
  };
  return t;
}

data::DatasetConfig import_dataset(const std::string& format, const ImportRequest& r, data::Diagnostics* diag) {
  const DatasetFormat* f = nullptr;
  std::string names;
  for (const auto& row : dataset_formats()) {
    if (format == row.name) f = &row;
    names += (names.empty() ? "" : ", ") + std::string(row.name);
  }
  if (!f) throw Error("--from: unknown format '" + format + "' (" + names + ")");
  if (!(r.base.d_max > 0)) throw Error("--d-max (metres, > 0) is required");
  if (!r.calibration.empty()) {
    fs::create_directories(r.dst);
    fs::copy_file(r.calibration, fs::path(r.dst) / "calibration.yaml", fs::copy_options::overwrite_existing);
  }
  return f->import(r, diag);
}

data::DatasetConfig convert_to_equirect(const std::string& src, const std::string& dst,
                                        const data::EquirectConvertOptions& o, data::Diagnostics* diag) {
  return data::convert_to_equirect(src, dst, o, diag);
}

}  // namespace omnidist::engine
