#include "omnidist/data/coco.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <optional>
#include <set>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/json_io.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/labels.hpp"

namespace fs = std::filesystem;

namespace omnidist::data {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Numbers of a JSON array, or empty when it is not an array of numbers.
std::vector<double> numbers(const Json* j) {
  std::vector<double> v;
  if (!j || !j->is_array()) return v;
  for (const auto& e : *j) {
    if (!e.is_number()) return {};
    v.push_back(e.get<double>());
  }
  return v;
}

// Ids are integers well inside int64; anything else must not reach the cast (UB).
bool integral_id(double v) { return std::abs(v) < 9e15 && v == std::floor(v); }

std::string id_str(const Json& j) {
  if (j.is_number()) {
    const double v = j.get<double>();
    return integral_id(v) ? std::to_string(int64_t(v)) : fmt::format("{:g}", v);
  }
  if (j.is_string()) return j.get<std::string>();
  return "?";
}

using Report = std::function<void(const std::string&)>;

// Category ids in increasing order become the class indices 0..nc-1.
std::map<int64_t, int> parse_categories(const Json& cats, const std::string& file,
                                        std::vector<std::string>& names) {
  std::map<int64_t, std::string> cat_names;
  for (const auto& c : cats) {
    const Json* id = json_find(c, "id");
    if (!id || !id->is_number() || !integral_id(id->get<double>()))
      throw InputError(file, 0, "category " + (id ? id_str(*id) : std::string("?")) + " without an integer id");
    const Json* nm = json_find(c, "name");
    cat_names[int64_t(id->get<double>())] =
        nm && nm->is_string() ? nm->get<std::string>() : "class" + id_str(*id);
  }
  std::map<int64_t, int> cat_index;
  for (auto& [id, name] : cat_names) {
    cat_index[id] = int(names.size());
    names.push_back(name);
  }
  return cat_index;
}

// Returns image id (as text) -> index into `images`; malformed entries are reported and skipped.
std::map<std::string, size_t> parse_images(const Json& entries, const std::string& image_dir,
                                           const Report& report, std::vector<CocoImage>& images) {
  std::map<std::string, size_t> by_id;
  for (const auto& im : entries) {
    const Json* id = json_find(im, "id");
    const Json* fn = json_find(im, "file_name");
    const Json* w = json_find(im, "width");
    const Json* h = json_find(im, "height");
    if (!id || !fn || !fn->is_string() || !w || !w->is_number() || !h || !h->is_number()) {
      report("image entry " + (id ? id_str(*id) : std::string("?")) +
             " needs id, file_name, width and height");
      continue;
    }
    // Checked as doubles before the cast to int (a width of 6e117 was UB).
    const double wd = w->get<double>(), hd = h->get<double>();
    auto side_ok = [](double v) { return v >= 1 && v <= 65536 && v == std::floor(v); };
    if (!side_ok(wd) || !side_ok(hd)) {
      report("image entry " + id_str(*id) + ": width and height must be integers in [1, 65536]");
      continue;
    }
    CocoImage ci;
    ci.size = cv::Size(int(wd), int(hd));
    ci.sample.path = (fs::path(image_dir) / fn->get<std::string>()).string();
    ci.sample.stem = fs::path(fn->get<std::string>()).stem().string();
    if (const Json* ch = json_find(im, "camera_height"); ch && ch->is_number())
      ci.sample.camera_height = float(ch->get<double>());
    if (const Json* cd = json_find(im, "condition"); cd && cd->is_string())
      ci.sample.condition = cd->get<std::string>();
    by_id[id_str(*id)] = images.size();
    images.push_back(std::move(ci));
  }
  return by_id;
}

// Box (and rotated-rectangle polygon) from rotated_box or bbox; false when neither is usable.
bool read_annotation_box(const Json& a, const CocoOptions& opt, Object& ob) {
  auto rb = numbers(json_find(a, "rotated_box"));
  auto bb = numbers(json_find(a, "bbox"));
  if (opt.use_rotated && rb.size() == 5) {
    std::vector<cv::Point2f> corners;
    ob.box = rotated_box_bounds(float(rb[0]), float(rb[1]), float(rb[2]), float(rb[3]),
                                float(rb[4]), &corners);
    ob.angle = float(rb[4]);
    if (opt.keep_polygons) ob.polygon = corners;
  } else if (bb.size() == 4) {
    ob.box = cv::Rect2f(float(bb[0]), float(bb[1]), float(bb[2]), float(bb[3]));
  } else {
    return false;
  }
  return true;
}

// Largest polygon part of the segmentation (by its bounds' area); empty when there is none.
std::vector<cv::Point2f> largest_segment(const Json& a) {
  std::vector<cv::Point2f> best;
  if (const Json* seg = json_find(a, "segmentation"); seg && seg->is_array()) {
    for (const auto& part : *seg) {
      auto v = numbers(&part);
      if (v.size() < 6 || v.size() % 2) continue;
      std::vector<cv::Point2f> p;
      for (size_t k = 0; k < v.size(); k += 2) p.emplace_back(float(v[k]), float(v[k + 1]));
      if (best.empty() || polygon_bounds(p).area() > polygon_bounds(best).area()) best = p;
    }
  }
  return best;
}

// The object an annotation describes on an image of `size`, or nullopt with `error` set.
std::optional<Object> annotation_object(const Json& a, const CocoOptions& opt,
                                        const std::map<int64_t, int>& cat_index, cv::Size size,
                                        std::string& error) {
  const Json* cid = json_find(a, "category_id");
  // Range-checked as a double before the cast (a category_id of 1.6e126 was UB).
  const double category = cid && cid->is_number() ? cid->get<double>() : -1.0;
  if (!integral_id(category) || !cat_index.count(int64_t(category))) {
    error = "unknown category_id";
    return std::nullopt;
  }
  Object ob;
  ob.cls = cat_index.at(int64_t(category));
  if (!read_annotation_box(a, opt, ob)) {
    error = "needs bbox [x, y, w, h] or rotated_box [cx, cy, w, h, angle]";
    return std::nullopt;
  }
  if (!(ob.box.width > 0 && ob.box.height > 0)) {
    error = "box with zero or negative size";
    return std::nullopt;
  }
  if (opt.keep_polygons) {
    auto best = largest_segment(a);
    if (!best.empty()) ob.polygon = best;
  }
  // Clip to the image (rotated corners of edge objects may leave it a bit).
  const cv::Rect2f frame(0, 0, float(size.width), float(size.height));
  const float area = ob.box.area();
  cv::Rect2f clipped = ob.box & frame;
  if (clipped.area() < 0.5f * area) {
    error = "box mostly outside the image";
    return std::nullopt;
  }
  ob.box = clipped;
  for (auto& p : ob.polygon) {
    p.x = std::clamp(p.x, 0.f, frame.width);
    p.y = std::clamp(p.y, 0.f, frame.height);
  }
  if (const Json* d = json_find(a, opt.distance_key); d && !d->is_null()) {
    if (!d->is_number() || (d->get<double>() < 0 && d->get<double>() != -1)) {
      error = "distance '" + opt.distance_key + "' must be a number >= 0 or -1";
      return std::nullopt;
    }
    ob.distance = float(d->get<double>());
  }
  return ob;
}

// Adds each annotation's object to its image; returns the images with a bad annotation.
std::set<size_t> parse_annotations(const Json& anns, const CocoOptions& opt,
                                   const std::map<int64_t, int>& cat_index,
                                   const std::map<std::string, size_t>& by_id, const Report& report,
                                   CocoSet& set) {
  std::set<size_t> bad;
  for (const auto& a : anns) {
    const Json* aj = json_find(a, "id");
    const std::string aid = aj ? id_str(*aj) : "?";
    const Json* iid = json_find(a, "image_id");
    auto it = iid ? by_id.find(id_str(*iid)) : by_id.end();
    if (it == by_id.end()) {
      report("annotation " + aid + ": unknown image_id");
      continue;
    }
    const size_t ii = it->second;
    if (const Json* crowd = json_find(a, "iscrowd"); crowd && crowd->is_number() && crowd->get<double>()) {
      ++set.skipped_crowd;
      continue;
    }
    CocoImage& img = set.images[ii];
    std::string error;
    std::optional<Object> ob = annotation_object(a, opt, cat_index, img.size, error);
    if (!ob) {
      report("annotation " + aid + ": " + error);
      bad.insert(ii);
      continue;
    }
    img.sample.objects.push_back(std::move(*ob));
  }
  return bad;
}

}  // namespace

cv::Rect2f rotated_box_bounds(float cx, float cy, float w, float h, float angle_deg,
                              std::vector<cv::Point2f>* corners) {
  const double a = angle_deg * kPi / 180, c = std::cos(a), s = std::sin(a);
  std::vector<cv::Point2f> pts;
  for (auto [dx, dy] : {std::pair{-w / 2., -h / 2.}, {w / 2., -h / 2.}, {w / 2., h / 2.},
                        {-w / 2., h / 2.}})
    pts.emplace_back(float(cx + c * dx + s * dy), float(cy - s * dx + c * dy));
  if (corners) *corners = pts;
  return polygon_bounds(pts);
}

CocoSet parse_coco(const std::string& text, const std::string& file, const std::string& image_dir,
                   const CocoOptions& opt, Diagnostics* diag) {
  const Report report = [&](const std::string& msg) {
    if (!diag) throw InputError(file, 0, msg);
    diag->warn(file, 0, msg);
  };
  Json root = parse_json(text, file);
  if (!root.is_object()) throw InputError(file, 1, "COCO file must hold a JSON object");
  const Json* images = json_find(root, "images");
  const Json* anns = json_find(root, "annotations");
  const Json* cats = json_find(root, "categories");
  if (!images || !images->is_array()) throw InputError(file, 0, "missing `images` array");
  if (!anns || !anns->is_array()) throw InputError(file, 0, "missing `annotations` array");
  if (!cats || !cats->is_array()) throw InputError(file, 0, "missing `categories` array");

  CocoSet set;
  const auto cat_index = parse_categories(*cats, file, set.names);
  const auto by_id = parse_images(*images, image_dir, report, set.images);
  const std::set<size_t> bad = parse_annotations(*anns, opt, cat_index, by_id, report, set);
  if (!bad.empty()) {
    std::vector<CocoImage> kept;
    for (size_t i = 0; i < set.images.size(); ++i)
      if (!bad.count(i)) kept.push_back(std::move(set.images[i]));
    set.images = std::move(kept);
  }
  return set;
}

CocoSet read_coco(const std::string& json_path, const std::string& image_dir,
                  const CocoOptions& opt, Diagnostics* diag) {
  return parse_coco(read_file(json_path), json_path, image_dir, opt, diag);
}

DatasetConfig import_coco(const std::map<std::string, CocoSplit>& splits, const std::string& out,
                          DatasetConfig base, const CocoOptions& opt, Diagnostics* diag) {
  OD_CHECK(!splits.empty(), "import_coco: no splits given");
  base.splits.clear();
  base.names.clear();
  DatasetWriter writer(out, base);
  std::vector<std::string> names;
  for (const auto& [split, src] : splits) {
    CocoSet set = read_coco(src.json, src.image_dir, opt, diag);
    if (names.empty()) names = set.names;
    OD_CHECK(names == set.names, src.json, ": categories differ from the other splits");
    auto dir = fs::path(out) / "images" / split;
    make_dirs(dir.string());
    size_t n = 0;
    for (auto& ci : set.images) {
      if (!fs::exists(ci.sample.path)) {
        if (!diag) throw InputError(ci.sample.path, 0, "image file missing");
        diag->warn(ci.sample.path, 0, "image file missing (listed in " + src.json + ")");
        continue;
      }
      auto dst = dir / fs::path(ci.sample.path).filename();
      fs::copy_file(ci.sample.path, dst, fs::copy_options::overwrite_existing);
      writer.add_labels(split, ci.sample, ci.size, dst.string());
      ++n;
    }
    spdlog::info("coco import: {} → {} images in split '{}' ({} crowd annotations skipped)",
                 src.json, n, split, set.skipped_crowd);
  }
  writer.set_names(names);
  return writer.finish();
}

}  // namespace omnidist::data
