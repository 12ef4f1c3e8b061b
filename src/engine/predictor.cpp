#include "omnidist/engine/predictor.hpp"
#include "omnidist/engine/run_outputs.hpp"

#include <fmt/format.h>

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/config_ranges.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/progress.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/letterbox.hpp"
#include "omnidist/data/loader.hpp"
#include "omnidist/engine/evaluator.hpp"
#include "omnidist/engine/overlay_labels.hpp"
#include "omnidist/engine/overlay_video.hpp"
#include "omnidist/engine/run_inputs.hpp"
#include "omnidist/eval/nms.hpp"
#include "omnidist/eval/plot.hpp"
#include "omnidist/eval/predictions.hpp"
#include "omnidist/model/int8_model.hpp"
#include "omnidist/model/device_precision.hpp"
#include "omnidist/model/torch_compat.hpp"

namespace fs = std::filesystem;

namespace omnidist::engine {

PredictOptions PredictOptions::from_config(const Config& cfg) {
  PredictOptions o;
  o.conf = cfg.get<double>("detect.conf");
  o.iou = cfg.get<double>("detect.iou");
  o.max_det = cfg.get<int>("detect.max_det");
  o.imgsz = data::LoaderOptions::from_config(cfg, /*train=*/false).imgsz;
  o.fp32_stem = RunInputs::from_config(cfg).fp32_stem;
  return o;
}

void PredictOptions::check_ranges() const {
  check_range("detect.conf", conf);
  check_range("detect.iou", iou);
  check_range("detect.max_det", max_det);
}

Predictor::Predictor(model::Yolo model, PredictOptions opt, std::vector<std::string> names, torch::Device device,
                     eval::DistanceEstimator* estimator)
    : model_(std::move(model)), opt_(opt), names_(std::move(names)), device_(device), estimator_(estimator) {
  opt_.check_ranges();
  model_->eval();
  if (!opt_.precision.empty()) {
    const auto p = model::choose_precision(opt_.precision, device_, "predictor");
    if (p == model::Precision::kINT8 && model::int8_site_count(*model_) == 0)
      throw Error("Predictor: precision int8 needs a model already set to int8 (load it with precision=int8)");
    if (p != model::Precision::kINT8 && model::to_dtype(p) != model::compute_dtype(*model_)) model::set_compute_dtype(*model_, model::to_dtype(p), opt_.fp32_stem);
  }
}

Predictor::Predictor(DecodedBackend backend, PredictOptions opt, std::vector<std::string> names,
                     eval::DistanceEstimator* estimator)
    : backend_(std::move(backend)), opt_(opt), names_(std::move(names)), device_(torch::kCPU), estimator_(estimator) {
  OD_CHECK(backend_.forward && backend_.layout.nc() > 0, "Predictor: empty backend");
  opt_.check_ranges();
}

void Predictor::set_calibration(eval::IntervalCalibration cal, double level) {
  check_range("eval.interval_level", level);
  // Refuses here a level the calibration cannot give (ConfigError naming eval.interval_level).
  interval_calibrated_ = cal.calibrated_at(level);
  if (!interval_calibrated_)
    spdlog::warn("distance intervals uncalibrated at {:g}%: {}; detections carry no interval (calibrate on a "
                 "larger split with omnidist calibrate, or lower eval.interval_level)",
                 100 * level, cal.uncalibrated_reason(level));
  // sigma: the half-width of the central 68.27 % interval (a table level, 0.68, for a calibration without scores).
  sigma_level_ = cal.exact() ? 0.6827 : 0.68;
  calibration_ = std::move(cal);
  interval_level_ = level;
}

std::vector<eval::Detection> Predictor::predict(const cv::Mat& bgr) {
  OD_CHECK(!bgr.empty() && bgr.type() == CV_8UC3, "predict: expects a BGR uint8 image");
  data::LetterboxOptions lo;
  lo.target = {opt_.imgsz, opt_.imgsz};
  if (backend_.forward) {
    lo.target = {backend_.width, backend_.height};  // a fixed-size graph: pad to exactly its input
  } else {
    lo.stride = static_cast<int>(model_->strides().back());
  }
  data::LetterboxInfo info;
  cv::Mat lb = data::letterbox(bgr, lo, &info);
  cv::Mat rgb;
  cv::cvtColor(lb, rgb, cv::COLOR_BGR2RGB);
  auto x = torch::from_blob(rgb.data, {1, rgb.rows, rgb.cols, 3}, torch::kUInt8)
               .permute({0, 3, 1, 2})
               .to(torch::kFloat32)
               .div_(255.0);
  std::vector<eval::Detection> dets;
  {
    model::compat::InferenceGuard guard;
    torch::Tensor decoded;
    camera_height_.reset();
    if (backend_.forward) {
      decoded = backend_.forward(x);
    } else {
      const model::ModelOutput out = model_->forward(model::compat::to_channels_last(x.to(device_)));
      decoded = out.decoded;
      if (out.height_m.defined() && out.height_m.numel() > 0) camera_height_ = out.height_m.flatten()[0].item<float>();
    }
    const model::AnchorLayout& layout = backend_.forward ? backend_.layout : model_->layout();
    const auto nms = eval::non_max_suppression(
        decoded, layout,
        eval::NmsOptions().conf_thres(opt_.conf).iou_thres(opt_.iou).multi_label(opt_.multi_label).max_det(opt_.max_det));
    dets = detections_from_nms(nms[0], info, layout);
  }
  if (estimator_) estimator_->estimate(bgr, bgr.size(), dets);
  if (calibration_ && !estimator_)
    for (auto& d : dets) {
      if (d.distance < 0 || d.distance_scale <= 0) continue;
      double lo, hi;
      // Too few calibration pairs for the level: no interval at all, never a made-up bound.
      if (interval_calibrated_) {
        calibration_->interval(d.distance, d.distance_scale, interval_level_, lo, hi);
        d.distance_lo = float(lo), d.distance_hi = float(hi);
      }
      calibration_->interval(d.distance, d.distance_scale, sigma_level_, lo, hi);
      // The head's σ as calibrated: a Laplace's is √2·b (its 68.27 % half-width is only ln(1/0.3173)·b).
      const double to_sigma = calibration_->family == "laplace" ? std::sqrt(2.0) / std::log(1.0 / (1.0 - 0.6827)) : 1.0;
      if (std::isfinite(hi)) d.distance_sigma = float(0.5 * (hi - lo) * to_sigma);
    }
  return dets;
}

cv::Mat Predictor::draw(const cv::Mat& bgr, const std::vector<eval::Detection>& dets) const {
  cv::Mat img = bgr.clone();
  std::vector<BoxLabel> labels;
  for (const auto& d : dets)
    labels.push_back({cv::Rect2d(d.x1, d.y1, d.x2 - d.x1, d.y2 - d.y1), label(d), eval::palette_color(d.cls)});
  draw_box_labels(img, labels);  // by decreasing score: the best keeps its place
  return img;
}

namespace {

bool is_image_file(const fs::path& p) {
  std::string e = p.extension().string();
  for (auto& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const char* x : {".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp"})
    if (e == x) return true;
  return false;
}

void write_jpg(const std::string& path, const cv::Mat& img) {
  std::vector<uchar> buf;
  OD_CHECK(cv::imencode(".jpg", img, buf, {cv::IMWRITE_JPEG_QUALITY, 92}), "could not encode ", path);
  write_file_atomic(path, std::string(buf.begin(), buf.end()));
}

}  // namespace

std::string Predictor::label(const eval::Detection& d) const {
  const std::string name = d.cls < static_cast<int>(names_.size()) ? names_[d.cls] : std::to_string(d.cls);
  if (d.distance >= 0 && d.has_interval()) {
    // Symmetric about d (linear normalisation, away from 0 m): d ± h; else the ends.
    const double h = 0.5 * (d.distance_hi - d.distance_lo), mid = 0.5 * (d.distance_hi + d.distance_lo);
    if (std::abs(mid - d.distance) <= 0.05 * std::max(h, 1e-3))
      return fmt::format("{} {:.2f} {:.1f} {} {:.1f} m", name, d.score, d.distance, kPlusMinus, h);
    return fmt::format("{} {:.2f} {:.1f} m [{:.1f}, {:.1f}]", name, d.score, d.distance, d.distance_lo, d.distance_hi);
  }
  if (d.distance >= 0 && calibration_ && !interval_calibrated_ && d.distance_scale > 0)
    return fmt::format("{} {:.2f} {:.1f} m (uncalibrated)", name, d.score, d.distance);
  if (d.distance >= 0) return fmt::format("{} {:.2f} {:.1f} m", name, d.score, d.distance);
  return fmt::format("{} {:.2f}", name, d.score);
}

namespace {

/// key: the image stem or "<video stem>_<frame>"; frame: the video frame index, -1 for an image.
using RecordFn = std::function<void(const std::string& key, const std::vector<eval::Detection>&, long frame)>;

// An image, or a folder of them: one overlay per image; a single image's
// detections are logged too.
void detect_images(Predictor& p, const std::string& source, const std::string& out_dir, bool save_overlays,
                   bool progress, const RecordFn& record) {
  const bool folder = fs::is_directory(source);
  const std::vector<std::string> files = folder ? data::list_images(source) : std::vector<std::string>{source};
  if (files.empty()) throw InputError(source, 0, "--source: the folder holds no images");
  std::vector<std::string> labels;
  size_t decoded = 0;
  std::unique_ptr<ProgressBar> bar;
  if (progress) bar = std::make_unique<ProgressBar>("detect", static_cast<int64_t>(files.size()), "img");
  for (const auto& f : files) {
    cv::Mat img = cv::imread(f, cv::IMREAD_COLOR);
    if (img.empty()) {
      spdlog::warn("{}: cannot decode image, skipped", f);
      continue;
    }
    ++decoded;
    const auto dets = p.predict(img);
    const std::string stem = fs::path(f).stem().string();
    record(stem, dets, -1);
    if (!folder)  // one image: its detections on the terminal too (after the bar)
      for (const auto& d : dets) labels.push_back(stem + ": " + p.label(d));
    if (save_overlays) write_jpg(out_dir + "/" + stem + ".jpg", p.draw(img, dets));
    if (bar) bar->update(1, std::to_string(dets.size()) + " objects");
  }
  if (bar) bar->finish();
  if (decoded == 0)
    throw InputError(source, 0, "--source: none of its " + std::to_string(files.size()) +
                                    " image(s) could be decoded: nothing to detect");
  for (const auto& l : labels) spdlog::info("{}", l);
}

// A video: frames keyed <stem>_<frame>, the overlay video renamed into place
// when complete (whole video or none).
void detect_video(Predictor& p, const std::string& source, const std::string& out_dir, bool save_overlays,
                  bool progress, const RecordFn& record, std::vector<std::string>& warnings) {
  cv::VideoCapture cap(source);
  if (!cap.isOpened()) throw InputError(source, 0, "--source: not an image, a folder or a readable video");
  const auto n = static_cast<int64_t>(cap.get(cv::CAP_PROP_FRAME_COUNT));
  const double fps = cap.get(cv::CAP_PROP_FPS) > 0 ? cap.get(cv::CAP_PROP_FPS) : 25.0;
  const std::string stem = fs::path(source).stem().string();
  OverlayVideo video(out_dir + "/" + stem + ".mp4", fps);
  std::unique_ptr<ProgressBar> bar;
  if (progress) bar = std::make_unique<ProgressBar>("detect", std::max<int64_t>(n, 1), "frame");
  cv::Mat frame;
  long k = 0;
  for (; cap.read(frame); ++k) {
    const auto dets = p.predict(frame);
    record(fmt::format("{}_{:06d}", stem, k), dets, k);
    if (save_overlays) video.write(p.draw(frame, dets));
    if (bar) bar->update(1, std::to_string(dets.size()) + " objects");
  }
  if (bar) bar->finish();
  if (k == 0) throw InputError(source, 0, "the video opened but no frame could be decoded (damaged or empty)");
  // The container's frame count is a promise the file may not keep: a copy
  // cut short reads fine up to the cut and then just ends.
  if (n > 0 && k < n) {
    warnings.push_back(fmt::format("{}: read {} of the {} frames its header announces (truncated or damaged); "
                                   "the detections cover the first {}", source, k, n, k));
    spdlog::warn("{}", warnings.back());
  }
  video.finish(" and detections.jsonl was not written");
}

}  // namespace

std::string default_detect_dir(const std::string& weights, std::string name) {
  const fs::path w(weights);
  // An exported file outside a run folder: under runs/<name>/, as Ultralytics' runs/detect/predict.
  if (w.extension() == ".onnx" && !fs::exists(w.parent_path() / "config.yaml")) {
    std::string stem = w.stem().string();
    return resolve_run_dir((fs::path("runs") / name).string(), stem, /*exist_ok=*/false, /*resume=*/false);
  }
  return resolve_run_dir(w.parent_path().string(), name, /*exist_ok=*/false, /*resume=*/false);
}

DetectSummary detect_source(Predictor& p, const std::string& source, const std::string& out_dir, bool save_overlays,
                            bool progress) {
  DetectSummary s;
  s.out_dir = out_dir;
  s.jsonl = out_dir + "/detections.jsonl";
  make_dirs(out_dir);
  std::string lines;
  const auto t0 = std::chrono::steady_clock::now();
  auto record = [&](const std::string& key, const std::vector<eval::Detection>& dets, long frame) {
    for (const auto& d : dets) {
      const std::string name = d.cls >= 0 && d.cls < int(p.names().size()) ? p.names()[d.cls] : "";
      lines += eval::format_prediction(key, d, name, frame) + "\n";
    }
    s.detections += static_cast<long>(dets.size());
    ++s.frames;
  };
  const fs::path src(source);
  if (!fs::exists(src)) throw InputError(source, 0, "--source: no such file or folder");
  if (fs::is_directory(src) || is_image_file(src))
    detect_images(p, source, out_dir, save_overlays, progress, record);
  else
    detect_video(p, source, out_dir, save_overlays, progress, record, s.warnings);
  write_file_atomic(s.jsonl, lines);
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s;
}

}  // namespace omnidist::engine
