#pragma once
// A split of a dataset folder: the list of images with their label, polygon
// and meta entries, and loading of one sample (decode + labels).
//
// Paths follow YOLOv5/7: the label of `<root>/images/<split>/x.jpg` is
// `<root>/labels/<split>/x.txt` (the last `images` component of the path
// replaced by `labels`; without one, the .txt lies next to the image), the
// polygons are under `polygons/` the same way, meta rows in
// `<root>/<meta>/<split>.csv`.
//
// Bad input (policy, see docs/datasets.md): a missing or corrupt image, or a
// label/polygon file with any malformed line, box outside the image or
// negative distance other than -1 → one counted warning per problem (file and
// line) and the whole sample is skipped (load() returns nullopt). Skipping the
// sample rather than the object keeps a half-read image from teaching the
// model that a real object is background.
#include <optional>
#include <string>
#include <vector>

#include "omnidist/data/dataset_config.hpp"
#include "omnidist/data/diagnostics.hpp"
#include "omnidist/data/sample.hpp"

namespace omnidist::data {

struct SampleRef {
  std::string image, labels, polygons, stem;
  float camera_height = -1;
  std::string condition;
};

/// Image files of a folder (jpg, jpeg, png, bmp, tif, tiff, webp), sorted.
std::vector<std::string> list_images(const std::string& dir);
/// The label path of an image (YOLO rule above) for a sibling kind ("labels", "polygons").
std::string sibling_path(const std::string& image, const std::string& kind);

class Dataset {
 public:
  Dataset() = default;
  /// Scan one split. Meta problems go to `diag` (logged warnings without one).
  Dataset(DatasetConfig cfg, const std::string& split, Diagnostics* diag = nullptr);
  /// `path`: dataset.yaml or the folder holding it.
  static Dataset open(const std::string& path, const std::string& split,
                      Diagnostics* diag = nullptr);

  size_t size() const { return refs_.size(); }
  bool empty() const { return refs_.empty(); }
  const SampleRef& ref(size_t i) const { return refs_.at(i); }
  const std::vector<SampleRef>& refs() const { return refs_; }
  const DatasetConfig& config() const { return cfg_; }
  const std::string& split() const { return split_; }
  /// Principal point in pixels of an image of `image_size`: the calibration's
  /// (scaled from its image size) when the dataset has one, else the centre.
  cv::Point2f principal_point(cv::Size image_size) const;
  /// Use only the first n samples (0 = all).
  void truncate(size_t n);

  /// Decode image i and read its labels and polygons. Problems are recorded in
  /// `diag` and give nullopt; without diag they throw InputError.
  std::optional<Sample> load(size_t i, Diagnostics* diag = nullptr) const;
  /// The same for a reference outside any dataset (`num_classes` > 0 checks class ids).
  static std::optional<Sample> load(const SampleRef& ref, Diagnostics* diag = nullptr,
                                    int num_classes = 0);

 private:
  DatasetConfig cfg_;
  std::string split_;
  std::vector<SampleRef> refs_;
  cv::Point2d calib_pp_;
  cv::Size calib_size_;
};

/// Writes a dataset folder: images, labels, polygons (when any object of the
/// sample has one), meta CSVs and dataset.yaml. add() is thread-safe so
/// generators and converters may write from several threads.
class DatasetWriter {
 public:
  /// `cfg.splits` is filled in by add() (images/<split>); the rest is written as given.
  DatasetWriter(std::string root, DatasetConfig cfg);
  ~DatasetWriter();
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;

  /// Write `s.image` as images/<split>/<s.stem><ext> (".jpg" or ".png") and its
  /// labels/polygons/meta. Boxes are in pixels of `s.image`.
  void add(const std::string& split, const Sample& s, const std::string& ext = ".jpg",
           int jpeg_quality = 95);
  /// Labels/polygons/meta for an image written elsewhere (e.g. copied), of size `size`.
  void add_labels(const std::string& split, const Sample& s, cv::Size size,
                  const std::string& image_file);
  size_t count(const std::string& split) const;
  /// Class names when they are known only after the writer was made.
  void set_names(std::vector<std::string> names);
  /// Set one `info` entry of dataset.yaml.
  void set_info(const std::string& key, const std::string& value);
  /// Write meta/<split>.csv (rows sorted by image) and dataset.yaml; returns the config.
  DatasetConfig finish();
  const std::string& root() const { return root_; }

 private:
  struct State;
  std::string root_;
  State* st_;
};

}  // namespace omnidist::data
