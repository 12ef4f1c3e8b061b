#include "omnidist/data/dataset.hpp"

#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <map>
#include <mutex>
#include <set>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/data/labels.hpp"
#include "omnidist/data/meta.hpp"
#include "omnidist/geometry/calibration.hpp"

namespace fs = std::filesystem;

namespace omnidist::data {
namespace {

bool is_image(const fs::path& p) {
  static const std::set<std::string> kExt = {".jpg", ".jpeg", ".png", ".bmp",
                                             ".tif", ".tiff", ".webp"};
  auto e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), ::tolower);
  return kExt.count(e) > 0;
}

// Images of a split: a folder, or a .txt list of image paths (YOLO style,
// relative to the dataset root).
std::vector<std::string> split_images(const DatasetConfig& cfg, const std::string& split) {
  auto p = cfg.split_path(split);
  if (fs::is_regular_file(p) && fs::path(p).extension() == ".txt") {
    std::vector<std::string> out;
    std::istringstream in(read_file(p));  // read_file drops a UTF-8 BOM
    std::string line;
    while (std::getline(in, line)) {
      while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
      if (!line.empty()) out.push_back(cfg.resolve(line));
    }
    return out;
  }
  if (!fs::is_directory(p))
    throw ConfigError(split, "image folder '" + p + "' does not exist");
  return list_images(p);
}

}  // namespace

std::vector<std::string> list_images(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && is_image(e.path())) out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  return out;
}

std::string sibling_path(const std::string& image, const std::string& kind) {
  fs::path p(image);
  std::vector<std::string> parts;
  for (const auto& c : p.parent_path()) parts.push_back(c.string());
  for (size_t k = parts.size(); k-- > 0;) {
    if (parts[k] == "images") {
      parts[k] = kind;
      fs::path q;
      for (const auto& c : parts) q /= c;
      return (q / (p.stem().string() + ".txt")).string();
    }
  }
  // No images/ component: labels next to the image, polygons as <stem>.polygons.txt.
  auto base = p.parent_path() / p.stem();
  return base.string() + (kind == "labels" ? ".txt" : "." + kind + ".txt");
}

Dataset::Dataset(DatasetConfig cfg, const std::string& split, Diagnostics* diag)
    : cfg_(std::move(cfg)), split_(split) {
  auto images = split_images(cfg_, split);
  // Meta problems are warnings even without `diag`: the images stay usable.
  Diagnostics local;
  auto meta = read_meta((fs::path(cfg_.resolve(cfg_.meta)) / (split + ".csv")).string(),
                        diag ? diag : &local);
  refs_.reserve(images.size());
  // A labels/ folder next to images/ that is missing (a typo, a failed copy)
  // would silently make every image background: say so once per split.
  if (!images.empty() && !fs::exists(fs::path(sibling_path(images.front(), "labels")).parent_path()))
    spdlog::warn("split '{}': no labels folder {} - every image counts as background", split,
                 fs::path(sibling_path(images.front(), "labels")).parent_path().string());
  for (auto& img : images) {
    SampleRef r;
    r.image = img;
    r.stem = fs::path(img).stem().string();
    r.labels = sibling_path(img, "labels");
    r.polygons = sibling_path(img, "polygons");
    auto it = meta.find(r.stem);
    if (it != meta.end()) {
      r.camera_height = it->second.camera_height;
      r.condition = it->second.condition;
    }
    refs_.push_back(std::move(r));
  }
  if (!cfg_.calibration.empty()) {
    auto cal = geometry::read_calibration(cfg_.calibration_path());
    calib_pp_ = cv::Point2d(cal.cx, cal.cy);
    calib_size_ = cv::Size(cal.width, cal.height);
  }
}

cv::Point2f Dataset::principal_point(cv::Size size) const {
  if (calib_size_.width <= 0 || calib_size_.height <= 0)
    return {size.width / 2.f, size.height / 2.f};
  return {float(calib_pp_.x * size.width / calib_size_.width),
          float(calib_pp_.y * size.height / calib_size_.height)};
}

void Dataset::truncate(size_t n) {
  if (n > 0 && n < refs_.size()) refs_.resize(n);
}

Dataset Dataset::open(const std::string& path, const std::string& split, Diagnostics* diag) {
  return Dataset(read_dataset_config(path), split, diag);
}

std::optional<Sample> Dataset::load(size_t i, Diagnostics* diag) const {
  return load(refs_.at(i), diag, cfg_.nc());
}

std::optional<Sample> Dataset::load(const SampleRef& ref, Diagnostics* diag, int num_classes) {
  auto problem = [&](const std::string& msg) -> std::optional<Sample> {
    if (!diag) throw InputError(ref.image, 0, msg);
    diag->warn(ref.image, 0, msg);
    return std::nullopt;
  };
  Sample s;
  s.path = ref.image;
  s.stem = ref.stem;
  s.camera_height = ref.camera_height;
  s.condition = ref.condition;
  if (!fs::exists(ref.image)) return problem("image file missing");
  s.image = cv::imread(ref.image, cv::IMREAD_COLOR);
  if (s.image.empty()) return problem("image cannot be decoded (corrupt or unsupported)");
  auto objects = read_labels(ref.labels, s.image.size(), diag, num_classes);
  if (!objects) return std::nullopt;
  if (!read_polygons(ref.polygons, s.image.size(), *objects, diag)) return std::nullopt;
  s.objects = std::move(*objects);
  return s;
}

// ---------------------------------------------------------------- writer

struct DatasetWriter::State {
  DatasetConfig cfg;
  mutable std::mutex mu;
  std::map<std::string, std::vector<MetaRow>> meta;
  std::set<std::string> made;  // folders already created
};

DatasetWriter::DatasetWriter(std::string root, DatasetConfig cfg)
    : root_(std::move(root)), st_(new State) {
  st_->cfg = std::move(cfg);
  st_->cfg.root = root_;
  make_dirs(root_);
}

DatasetWriter::~DatasetWriter() { delete st_; }

void DatasetWriter::add(const std::string& split, const Sample& s, const std::string& ext,
                        int jpeg_quality) {
  OD_CHECK(!s.image.empty(), "DatasetWriter: sample '", s.stem, "' has no image");
  OD_CHECK(!s.stem.empty(), "DatasetWriter: sample without a stem");
  std::vector<uchar> buf;
  std::vector<int> params;
  if (ext == ".jpg" || ext == ".jpeg") params = {cv::IMWRITE_JPEG_QUALITY, jpeg_quality};
  OD_CHECK(cv::imencode(ext, s.image, buf, params), "cannot encode ", s.stem, ext);
  auto dir = (fs::path(root_) / "images" / split).string();
  {
    std::lock_guard<std::mutex> lk(st_->mu);
    if (st_->made.insert(dir).second) make_dirs(dir);
  }
  auto file = (fs::path(dir) / (s.stem + ext)).string();
  write_file_atomic(file, std::string(buf.begin(), buf.end()));
  add_labels(split, s, s.image.size(), file);
}

void DatasetWriter::add_labels(const std::string& split, const Sample& s, cv::Size size,
                               const std::string& image_file) {
  auto img = (fs::path(root_) / "images" / split / fs::path(image_file).filename()).string();
  write_labels(sibling_path(img, "labels"), s.objects, size);
  bool any_poly = std::any_of(s.objects.begin(), s.objects.end(),
                              [](const Object& o) { return !o.polygon.empty(); });
  const auto poly_path = sibling_path(img, "polygons");
  if (any_poly) {
    write_polygons(poly_path, s.objects, size);
  } else if (fs::exists(poly_path)) {
    fs::remove(poly_path);  // a stale file from an earlier write would misalign objects
  }
  std::lock_guard<std::mutex> lk(st_->mu);
  st_->cfg.splits[split] = "images/" + split;
  st_->meta[split].push_back(
      MetaRow{fs::path(image_file).filename().string(), s.camera_height, s.condition});
}

size_t DatasetWriter::count(const std::string& split) const {
  std::lock_guard<std::mutex> lk(st_->mu);
  auto it = st_->meta.find(split);
  return it == st_->meta.end() ? 0 : it->second.size();
}

void DatasetWriter::set_names(std::vector<std::string> names) {
  std::lock_guard<std::mutex> lk(st_->mu);
  st_->cfg.names = std::move(names);
}

void DatasetWriter::set_info(const std::string& key, const std::string& value) {
  std::lock_guard<std::mutex> lk(st_->mu);
  st_->cfg.info[key] = value;
}

DatasetConfig DatasetWriter::finish() {
  std::lock_guard<std::mutex> lk(st_->mu);
  for (auto& [split, rows] : st_->meta) {
    std::sort(rows.begin(), rows.end(),
              [](const MetaRow& a, const MetaRow& b) { return a.image < b.image; });
    write_meta((fs::path(root_) / st_->cfg.meta / (split + ".csv")).string(), rows);
  }
  write_dataset_config((fs::path(root_) / "dataset.yaml").string(), st_->cfg);
  return st_->cfg;
}

}  // namespace omnidist::data
