// Writing a synthetic dataset folder: one worker thread per core renders
// whole images; every file depends on (options, image index) only. Also the
// helpers the sequence writer shares: image files, the output folder check,
// the worker pool with its progress bar.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <functional>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <thread>

#include <spdlog/spdlog.h>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/progress.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/data/dataset_config.hpp"
#include "omnidist/data/labels.hpp"
#include "omnidist/data/meta.hpp"
#include "omnidist/data/synth.hpp"
#include "synth_internal.hpp"

namespace omnidist::data {
namespace {

const char* kSplits[3] = {"train", "val", "test"};

std::string fmt_num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

struct ImageResult {
  MetaRow meta;
  int objects = 0;
};

ImageResult write_image(const SynthPreset& p, const SynthOptions& o, int index) {
  SynthScene scene = sample_synth_scene(p, o, index);
  SynthRendered r = render_synth_scene(scene, o.supersample);
  const std::string split = kSplits[synth_split(index)], stem = synth_stem(index);
  const std::string name = stem + "." + o.ext;
  synth_detail::write_image_file(o.out + "/images/" + split + "/" + name, r.image);

  std::vector<Object> objects;
  for (auto& ro : r.objects) {
    Object ob;
    ob.cls = ro.cls;
    ob.box = cv::Rect2f(float(ro.box.x1), float(ro.box.y1), float(ro.box.width()),
                        float(ro.box.height()));
    ob.distance = float(ro.distance);
    ob.polygon = ro.polygon;
    objects.push_back(std::move(ob));
  }
  cv::Size size(r.image.cols, r.image.rows);
  write_file_atomic(o.out + "/labels/" + split + "/" + stem + ".txt", format_labels(objects, size));
  write_file_atomic(o.out + "/polygons/" + split + "/" + stem + ".txt",
                    format_polygons(objects, size));
  ImageResult res;
  res.meta.image = name;
  res.meta.camera_height = float(scene.camera.pose().height);
  res.meta.condition = scene.condition;
  res.objects = int(objects.size());
  return res;
}

// A dataset written over another would keep the other's extra images beside
// a dataset.yaml that says n: the new count.
void clear_output_folder(const SynthOptions& o) {
  synth_detail::clear_output_folder(o.out, o.overwrite, "dataset",
                                    {"images", "labels", "polygons", "meta", "dataset.yaml", "calibration.yaml"});
}

DatasetConfig synth_dataset_config(const SynthPreset& p, const SynthOptions& o) {
  DatasetConfig cfg;
  cfg.names = p.names;
  for (const char* split : kSplits) cfg.splits[split] = std::string("images/") + split;
  cfg.d_max = float(p.d_max);
  cfg.projection = "fisheye";
  cfg.calibration = "calibration.yaml";
  cfg.distance = "ground";
  cfg.meta = "meta";
  cfg.info = {{"generator", "omnidist synth"}, {"preset", p.name},
              {"n", std::to_string(o.n)},      {"seed", std::to_string(o.seed)},
              {"imgsz", std::to_string(o.imgsz)}, {"perturb", fmt_num(o.perturb)},
              {"supersample", std::to_string(o.supersample)},
              {"contact", "nearest footprint point"}};
  return cfg;
}

// Renders and writes images 0..n-1 on `workers` threads.
std::vector<ImageResult> write_images(const SynthPreset& p, const SynthOptions& o, int workers) {
  std::vector<ImageResult> results(o.n);
  synth_detail::for_each_index(o.n, workers, o.progress ? "synth " + p.name : "", "img",
                               [&](int i) { results[i] = write_image(p, o, i); });
  return results;
}

}  // namespace

namespace synth_detail {

void write_image_file(const std::string& path, const cv::Mat& image) {
  const std::string ext = std::filesystem::path(path).extension().string();
  std::vector<uchar> bytes;
  std::vector<int> params;
  if (ext == ".jpg") params = {cv::IMWRITE_JPEG_QUALITY, 95};
  else params = {cv::IMWRITE_PNG_COMPRESSION, 1};  // speed over size
  OD_CHECK(cv::imencode(ext, image, bytes, params), "synth: could not encode ", path);
  write_file_atomic(path, std::string(bytes.begin(), bytes.end()));
}

void clear_output_folder(const std::string& out, bool overwrite, const std::string& what,
                         std::initializer_list<const char*> entries) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(out) || fs::is_empty(out)) return;
  if (!overwrite)
    throw InputError(out, 0, "--out is not empty: pass --overwrite to replace the " + what +
                                 " there, or choose another folder");
  for (const char* entry : entries) fs::remove_all(fs::path(out) / entry);
}

int default_workers(int requested, int n) {
  // One worker more than cores by default: atomic writes wait on fsync (~25 ms
  // an image here), and the extra thread renders meanwhile.
  return std::max(1, std::min(requested > 0 ? requested : hardware_threads() + 1, n));
}

void for_each_index(int n, int workers, const std::string& progress_label, const std::string& unit,
                    const std::function<void(int)>& fn) {
  std::atomic<int> next{0}, done{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex error_mu;
  auto work = [&]() {
    for (int i; !failed && (i = next++) < n;) {
      try {
        fn(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mu);
        if (!error) error = std::current_exception();
        failed = true;
      }
      ++done;
    }
  };
  std::vector<std::thread> pool;
  for (int w = 0; w < workers; ++w) pool.emplace_back(work);
  if (!progress_label.empty()) {
    ProgressBar bar(progress_label, n, unit);
    int shown = 0;
    while (shown < n && !failed) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      int d = done.load();
      if (d > shown) bar.update(d - shown);
      shown = d;
    }
    bar.finish();
  }
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace synth_detail

SynthSummary generate_synth_dataset(const SynthOptions& o) {
  OD_CHECK(o.n > 0, "synth: --n must be positive, got ", o.n);
  OD_CHECK(!o.out.empty(), "synth: missing output folder (--out)");
  OD_CHECK(o.ext == "png" || o.ext == "jpg", "synth: image format must be png or jpg, got '",
           o.ext, "'");
  OD_CHECK(o.perturb >= 0, "synth: --perturb must be >= 0, got ", o.perturb);
  const SynthPreset p = synth_preset(o);
  clear_output_folder(o);

  for (const char* sub : {"images", "labels", "polygons"})
    for (const char* split : kSplits) make_dirs(o.out + "/" + sub + "/" + split);
  make_dirs(o.out + "/meta");
  geometry::write_calibration(o.out + "/calibration.yaml", p.nominal);
  write_dataset_config(o.out + "/dataset.yaml", synth_dataset_config(p, o));

  const int workers = synth_detail::default_workers(o.workers, o.n);
  auto t0 = std::chrono::steady_clock::now();
  const std::vector<ImageResult> results = write_images(p, o, workers);

  SynthSummary sum;
  sum.per_split.assign(3, 0);
  std::vector<std::vector<MetaRow>> meta(3);
  for (int i = 0; i < o.n; ++i) {
    int s = synth_split(i);
    meta[s].push_back(results[i].meta);
    ++sum.per_split[s];
    sum.objects += results[i].objects;
  }
  for (int s = 0; s < 3; ++s) write_meta(o.out + "/meta/" + kSplits[s] + ".csv", meta[s]);
  sum.images = o.n;
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  sum.images_per_s = sum.images / std::max(sum.seconds, 1e-9);
  spdlog::info("synth {}: {} images ({} train, {} val, {} test), {} objects in {:.1f} s ({:.1f} img/s, {} workers) -> {}",
               p.name, sum.images, sum.per_split[0], sum.per_split[1], sum.per_split[2],
               sum.objects, sum.seconds, sum.images_per_s, workers, o.out);
  for (int s = 0; s < 3; ++s)  // index % 10: 0-7 train, 8 val, 9 test
    if (sum.per_split[s] == 0)
      spdlog::warn("synth: the {} split is empty ({} images give none; use --n 10 or more for every split)", kSplits[s],
                   o.n);
  return sum;
}

}  // namespace omnidist::data
