#include "omnidist/data/convert.hpp"

#include <fmt/format.h>

#include <opencv2/imgproc.hpp>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <thread>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/progress.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/geometry/calibration.hpp"
#include "omnidist/geometry/equirect.hpp"

namespace fs = std::filesystem;

namespace omnidist::data {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// Mapper and remap tables for one fisheye image size (built once).
struct Tables {
  std::unique_ptr<geometry::EquirectMapper> mapper;
  cv::Mat mx, my;
};

// Looks up (building on first use) the tables of an image size; safe across workers.
using TablesFor = std::function<std::shared_ptr<Tables>(cv::Size)>;

// The calibration is scaled when an image's size differs from the calibrated one.
std::shared_ptr<Tables> make_tables(const geometry::Calibration& calib, cv::Size sz,
                                    const EquirectConvertOptions& opt) {
  auto t = std::make_shared<Tables>();
  auto cal = (sz.width == calib.width && sz.height == calib.height)
                 ? calib
                 : calib.scaled(sz.width, sz.height);
  geometry::Camera cam(cal.lens, cal.cx, cal.cy, cal.width, cal.height);
  geometry::EquirectOptions eo;
  eo.width = opt.width > 0 ? opt.width : 2 * sz.width;
  eo.height = opt.height > 0 ? opt.height : sz.height / 2;
  eo.theta_min = opt.theta_min_deg * kDeg;
  eo.theta_max = opt.theta_max_deg * kDeg;
  t->mapper = std::make_unique<geometry::EquirectMapper>(cam, eo);
  std::tie(t->mx, t->my) = t->mapper->equirect_maps();
  return t;
}

// The source config as an equirect one (splits are refilled by the writer).
DatasetConfig equirect_config(const DatasetConfig& in) {
  DatasetConfig out = in;
  out.projection = "equirect";
  out.calibration.clear();
  out.splits.clear();
  out.info["source"] = fs::absolute(in.root).lexically_normal().string();
  out.info["fisheye_calibration"] = "calibration_fisheye.yaml";
  return out;
}

// Objects mapped into the panorama; a box across the seam becomes two, one outside the polar
// range none.
std::vector<Object> equirect_objects(const std::vector<Object>& objects,
                                     const geometry::EquirectMapper& mapper) {
  const int W = mapper.width(), H = mapper.height();
  std::vector<Object> objs;
  for (const auto& o : objects) {
    geometry::PixelBox pb{o.box.x, o.box.y, o.box.x + o.box.width,
                          o.box.y + o.box.height};
    auto eb = mapper.box_to_equirect(pb);
    for (const auto& part : geometry::split_at_seam(eb, W)) {
      double x1 = std::clamp(part.x1, 0.0, double(W)), x2 = std::clamp(part.x2, 0.0, double(W));
      double y1 = std::clamp(part.y1, 0.0, double(H)), y2 = std::clamp(part.y2, 0.0, double(H));
      if (x2 - x1 < 1 || y2 - y1 < 1) continue;  // outside the polar range
      Object e = o;
      e.polygon.clear();
      e.box = cv::Rect2f(float(x1), float(y1), float(x2 - x1), float(y2 - y1));
      objs.push_back(std::move(e));
    }
  }
  return objs;
}

// Converts and writes one split on `opt.threads` workers; `mu` guards the progress bar and the
// first error (and is the lock `tables_for` takes).
void convert_split(const DatasetConfig& in, const char* split, const EquirectConvertOptions& opt,
                   Diagnostics* diag, const TablesFor& tables_for, std::mutex& mu,
                   DatasetWriter& writer) {
  Dataset ds(in, split, diag);
  std::atomic<size_t> next{0};
  std::unique_ptr<ProgressBar> bar;
  if (opt.progress)
    bar = std::make_unique<ProgressBar>(std::string("equirect ") + split, int64_t(ds.size()),
                                        "img");
  std::exception_ptr err;
  auto work = [&] {
    try {
      for (size_t i = next++; i < ds.size(); i = next++) {
        auto s = ds.load(i, diag);
        if (bar) {
          std::lock_guard<std::mutex> lk(mu);
          bar->update(1);
        }
        if (!s) continue;
        auto t = tables_for(s->image.size());
        cv::Mat eq;
        cv::remap(s->image, eq, t->mx, t->my, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                  cv::Scalar::all(0));
        std::vector<Object> objs = equirect_objects(s->objects, *t->mapper);
        s->image = eq;
        s->objects = std::move(objs);
        auto ext = fs::path(s->path).extension().string();
        if (ext != ".png" && ext != ".jpg") ext = ".png";
        writer.add(split, *s, ext, opt.jpeg_quality);
      }
    } catch (...) {
      std::lock_guard<std::mutex> lk(mu);
      if (!err) err = std::current_exception();
      next = ds.size();
    }
  };
  std::vector<std::thread> pool;
  for (int k = 1; k < std::max(1, opt.threads); ++k) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
  if (bar) bar->finish();
  if (err) std::rethrow_exception(err);
}

}  // namespace

DatasetConfig convert_to_equirect(const std::string& src, const std::string& dst,
                                  const EquirectConvertOptions& opt, Diagnostics* diag) {
  DatasetConfig in = read_dataset_config(src);
  if (in.equirect()) throw ConfigError("projection", "source dataset is already equirect");
  if (in.calibration.empty())
    throw ConfigError("calibration", "convert --to equirect needs the dataset's calibration file");
  const auto calib = geometry::read_calibration(in.calibration_path());

  DatasetConfig out = equirect_config(in);
  make_dirs(dst);
  fs::copy_file(in.calibration_path(), fs::path(dst) / "calibration_fisheye.yaml",
                fs::copy_options::overwrite_existing);
  DatasetWriter writer(dst, out);

  std::mutex mu;
  std::map<std::pair<int, int>, std::shared_ptr<Tables>> tables;
  const TablesFor tables_for = [&](cv::Size sz) {
    std::lock_guard<std::mutex> lk(mu);
    auto& t = tables[{sz.width, sz.height}];
    if (!t) t = make_tables(calib, sz, opt);
    return t;
  };
  for (const char* split : {"train", "val", "test"}) {
    if (!in.splits.count(split)) continue;
    convert_split(in, split, opt, diag, tables_for, mu, writer);
  }
  if (!tables.empty()) {
    const auto& m = *tables.begin()->second->mapper;
    out.info["equirect_width"] = std::to_string(m.width());
    out.info["equirect_height"] = std::to_string(m.height());
    auto num = [](double v) { return fmt::format("{:.6g}", v); };
    out.info["theta_min_deg"] = num(opt.theta_min_deg);
    out.info["theta_max_deg"] =
        num(opt.theta_max_deg > 0 ? opt.theta_max_deg : calib.lens.max_theta() / kDeg);
  }
  for (auto& [k, v] : out.info) writer.set_info(k, v);
  return writer.finish();
}

}  // namespace omnidist::data
