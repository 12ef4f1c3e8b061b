#include "omnidist/data/dataset_check.hpp"

#include <fmt/format.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "omnidist/core/error.hpp"
#include "omnidist/core/progress.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/meta.hpp"
#include "omnidist/geometry/calibration.hpp"

namespace fs = std::filesystem;

namespace omnidist::data {
namespace {

// Counts images with meta rows and label files, and warns about shared stems and label files
// without an image.
void check_files(const DatasetConfig& cfg, const std::string& split, const Dataset& ds,
                 Diagnostics& diag, SplitSummary& s) {
  auto meta = read_meta((fs::path(cfg.resolve(cfg.meta)) / (split + ".csv")).string(), nullptr);
  // Two images with one stem share one label file.
  std::map<std::string, std::string> stems;
  for (const auto& r : ds.refs()) {
    auto [it, fresh] = stems.emplace(r.stem, r.image);
    if (!fresh) diag.warn(r.image, 0, "same stem as " + it->second + " (they share a label file)");
    if (meta.count(r.stem)) ++s.with_meta;
    if (!fs::exists(r.labels)) ++s.without_label_file;
  }
  // Label files without an image.
  if (!ds.refs().empty()) {
    auto dir = fs::path(ds.refs()[0].labels).parent_path();
    if (fs::is_directory(dir))
      for (const auto& e : fs::directory_iterator(dir))
        if (e.path().extension() == ".txt" && !stems.count(e.path().stem().string()))
          diag.warn(e.path().string(), 0, "label file without an image");
  }
}

// Adds one loaded sample to the summary; `dsum` and `dn` collect the known distances' mean.
void add_sample(const Sample& smp, double d_max, SplitSummary& s, double& dsum, size_t& dn) {
  ++s.usable;
  if (smp.objects.empty()) ++s.background;
  bool poly = false;
  for (const auto& o : smp.objects) {
    ++s.objects;
    poly = poly || !o.polygon.empty();
    ++s.classes[size_t(o.cls)];  // ids were checked against the names on load
    if (!o.has_distance()) {
      ++s.unknown_distance;
      continue;
    }
    double d = o.distance;
    dsum += d, ++dn;
    s.d_min = std::min(s.d_min, d);
    s.d_max_seen = std::max(s.d_max_seen, d);
    if (d > d_max) {
      ++s.beyond_d_max;
    } else {
      size_t b = std::min<size_t>(9, size_t(d / d_max * 10));
      ++s.distance_bins[b];
    }
  }
  if (poly) ++s.with_polygons;
}

SplitSummary check_split(const DatasetConfig& cfg, const std::string& split, Diagnostics& diag,
                         int threads, bool progress) {
  SplitSummary s;
  s.split = split;
  s.classes.assign(size_t(cfg.nc()), 0);
  s.distance_bins.assign(10, 0);
  std::optional<Dataset> ds;
  try {
    ds.emplace(cfg, split, &diag);
  } catch (const Error& e) {
    diag.warn(cfg.split_path(split), 0, e.what());
    return s;
  }
  s.images = ds->size();
  // Training refuses an empty train/val split; say it here first.
  if (s.images == 0) diag.warn(cfg.split_path(split), 0, "split '" + split + "' has no images");
  check_files(cfg, split, *ds, diag, s);

  std::mutex mu;
  double dsum = 0;
  size_t dn = 0;
  s.d_min = 1e300;
  std::atomic<size_t> next{0};
  std::unique_ptr<ProgressBar> bar;
  if (progress) bar = std::make_unique<ProgressBar>("check " + split, int64_t(ds->size()), "img");
  auto work = [&] {
    for (size_t i = next++; i < ds->size(); i = next++) {
      auto smp = ds->load(i, &diag);
      std::lock_guard<std::mutex> lk(mu);
      if (bar) bar->update(1);
      if (smp) add_sample(*smp, cfg.d_max, s, dsum, dn);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::max(1, threads); ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (bar) bar->finish();
  if (dn == 0) s.d_min = 0;
  s.d_mean = dn ? dsum / double(dn) : 0;
  return s;
}

std::string bar(size_t n, size_t max, int width = 30) {
  int k = max ? int(double(n) / double(max) * width + 0.5) : 0;
  return std::string(size_t(k), '#');
}

}  // namespace

// A generated dataset says how many images it made (`info: {n: …}`): a folder
// that holds more or fewer was written over, or is incomplete.
void check_generated_count(const CheckReport& r, const std::string& path, Diagnostics& diag) {
  const auto it = r.config.info.find("n");
  if (it == r.config.info.end()) return;
  size_t found = 0;
  for (const auto& s : r.splits) found += s.images;
  if (std::to_string(found) != it->second)
    diag.warn(fs::is_directory(path) ? (fs::path(path) / "dataset.yaml").string() : path, 0,
              "info.n says " + it->second + " generated images, but the splits hold " + std::to_string(found) +
                  " (written over another dataset, or incomplete?)");
}

CheckReport check_dataset(const std::string& path, int threads, bool progress) {
  CheckReport r;
  r.config = read_dataset_config(path);
  Diagnostics diag;
  diag.set_quiet(true);
  if (!r.config.calibration.empty()) {
    try {
      geometry::read_calibration(r.config.calibration_path());
    } catch (const InputError& e) {
      diag.warn(e.file(), e.line(), std::string(e.what()).substr(e.file().size() + 2));
    } catch (const Error& e) {
      diag.warn(r.config.calibration_path(), 0, e.what());
    }
    // The calibration is read by Dataset too; check splits without it if broken.
    if (diag.count()) r.config.calibration.clear();
  }
  for (const char* split : {"train", "val", "test"})
    if (r.config.splits.count(split))
      r.splits.push_back(check_split(r.config, split, diag, threads, progress));
  check_generated_count(r, path, diag);
  r.issues = diag.issues();
  return r;
}

std::string format_check_report(const CheckReport& r, long max_issues) {
  std::string out;
  const auto& c = r.config;
  out += fmt::format("dataset {}: {} class(es), d_max {:g} m, projection {}{}\n", c.root, c.nc(), c.d_max,
                     c.projection, c.calibration.empty() ? "" : ", calibration " + c.calibration);
  for (const auto& s : r.splits) {
    out += fmt::format("\n[{}] {} images, {} usable ({} without objects, {} without a label file), {} objects, {} with "
                       "polygons, {} with meta\n",
                       s.split, s.images, s.usable, s.background, s.without_label_file, s.objects, s.with_polygons,
                       s.with_meta);
    size_t cmax = 0;
    for (auto n : s.classes) cmax = std::max(cmax, n);
    out += "  classes:\n";
    for (size_t k = 0; k < s.classes.size(); ++k) {
      out += fmt::format("    {:>2} {:<14} {:>7} {}\n", k, c.names[k], s.classes[k], bar(s.classes[k], cmax));
    }
    out += fmt::format("  distances (m): min {:.2f}  mean {:.2f}  max {:.2f}  unknown {}  > d_max {}\n", s.d_min,
                       s.d_mean, s.d_max_seen, s.unknown_distance, s.beyond_d_max);
    size_t dmax = 0;
    for (auto n : s.distance_bins) dmax = std::max(dmax, n);
    for (size_t b = 0; b < s.distance_bins.size(); ++b) {
      out += fmt::format("    {:>7.1f}-{:<7.1f} {:>7} {}\n", c.d_max * b / 10.0, c.d_max * (b + 1) / 10.0,
                         s.distance_bins[b], bar(s.distance_bins[b], dmax));
    }
  }
  out += fmt::format("\n{} problem(s){}\n", r.issues.size(), r.issues.empty() ? "" : ":");
  long shown = 0;
  for (const auto& i : r.issues) {
    if (max_issues >= 0 && shown >= max_issues) {
      out += "  ... " + std::to_string(r.issues.size() - size_t(shown)) + " more\n";
      break;
    }
    out += "  " + i.str() + "\n";
    ++shown;
  }
  return out;
}

}  // namespace omnidist::data
