#include "omnidist/engine/track_source.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <map>
#include <set>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/interrupt.hpp"
#include "omnidist/core/json_io.hpp"
#include "omnidist/core/progress.hpp"
#include "omnidist/engine/overlay_labels.hpp"
#include "omnidist/engine/overlay_video.hpp"
#include "omnidist/engine/run_inputs.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/dataset_config.hpp"
#include "omnidist/track/byte_tracker.hpp"
#include "omnidist/track/mot_io.hpp"

namespace omnidist::engine {

namespace fs = std::filesystem;

namespace {

struct Frame {
  cv::Mat image;
  double time = 0;  ///< seconds from the start
};

// Frames of a video, a folder or a camera, with their times.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual bool next(Frame& f) = 0;
  double fps = 0;
  int64_t total = 0;  ///< 0: unknown (a camera)
  std::string stem;
  long unreadable = 0;  ///< frames of a folder that did not decode (their time passes)
};

class VideoSource : public FrameSource {
 public:
  VideoSource(cv::VideoCapture cap, double fps_setting, const std::string& source, bool camera)
      : cap_(std::move(cap)), camera_(camera) {
    const double own = cap_.get(cv::CAP_PROP_FPS);
    fps = fps_setting > 0 ? fps_setting : (std::isfinite(own) && own > 0 && own < 1000 ? own : 0);
    if (fps <= 0 && !camera)
      throw InputError(source, 0, "the video records no frame rate: give it with --fps (track.fps)");
    if (fps <= 0) fps = 30;
    total = camera ? 0 : std::max<int64_t>(0, static_cast<int64_t>(cap_.get(cv::CAP_PROP_FRAME_COUNT)));
    t0_ = std::chrono::steady_clock::now();
  }
  bool next(Frame& f) override {
    if (!cap_.read(f.image)) return false;
    if (camera_) {
      f.time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    } else {
      // The container's timestamp: a gap or a repeat shows dropped or duplicated frames.
      const double ms = cap_.get(cv::CAP_PROP_POS_MSEC);
      f.time = std::isfinite(ms) && ms >= 0 && read_ > 0 ? ms / 1000.0 : read_ / fps;
    }
    ++read_;
    return true;
  }

 private:
  cv::VideoCapture cap_;
  bool camera_;
  long read_ = 0;
  std::chrono::steady_clock::time_point t0_;
};

class FolderSource : public FrameSource {
 public:
  FolderSource(const std::string& folder, double rate) : files_(data::list_images(folder)) {
    if (files_.empty()) throw InputError(folder, 0, "--source: the folder holds no images");
    fps = rate;
    total = static_cast<int64_t>(files_.size());
  }
  bool next(Frame& f) override {
    while (i_ < files_.size()) {
      const size_t k = i_++;
      f.image = cv::imread(files_[k], cv::IMREAD_COLOR);
      f.time = static_cast<double>(k) / fps;
      if (!f.image.empty()) return true;
      spdlog::warn("{}: cannot decode image, skipped (the tracker steps over it)", files_[k]);
      ++unreadable;
    }
    return false;
  }

 private:
  std::vector<std::string> files_;
  size_t i_ = 0;
};

std::unique_ptr<FrameSource> open_source(const std::string& source, double fps_setting, double folder_default) {
  std::unique_ptr<FrameSource> s;
  if (is_camera_index(source)) {
    cv::VideoCapture cap(std::stoi(source));
    if (!cap.isOpened()) throw InputError(source, 0, "--source: camera " + source + " cannot be opened");
    s = std::make_unique<VideoSource>(std::move(cap), fps_setting, source, true);
    s->stem = "camera" + source;
    return s;
  }
  if (!fs::exists(source)) throw InputError(source, 0, "--source: no such file, folder or camera index");
  if (fs::is_directory(source)) {
    const double seq = sequence_frame_rate(source);
    s = std::make_unique<FolderSource>(source, fps_setting > 0 ? fps_setting : seq > 0 ? seq : folder_default);
    const fs::path p = fs::path(source).lexically_normal();
    s->stem = (p.filename() == "img1" || p.filename().empty() ? p.parent_path().filename() : p.filename()).string();
    if (s->stem.empty()) s->stem = "frames";
    return s;
  }
  cv::VideoCapture cap(source);
  if (!cap.isOpened()) throw InputError(source, 0, "--source: not a folder of frames or a readable video");
  s = std::make_unique<VideoSource>(std::move(cap), fps_setting, source, false);
  s->stem = fs::path(source).stem().string();
  return s;
}

cv::Scalar id_colour(int id) {
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar((id * 47) % 180, 200, 255)), bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const auto c = bgr.at<cv::Vec3b>(0, 0);
  return cv::Scalar(c[0], c[1], c[2]);
}

std::string track_label(const track::TrackOutput& t, const std::vector<std::string>& names) {
  std::string s = fmt::format("#{} {}", t.id, t.cls >= 0 && t.cls < int(names.size()) ? names[size_t(t.cls)] : "");
  if (t.distance >= 0)
    s += fmt::format(" {:.1f} {} {:.1f} m {:+.1f} m/s", t.distance, kPlusMinus, t.range_sigma, t.range_rate);
  // What is coming: the closest approach ahead, and the time to collision while it closes in.
  if (std::isfinite(t.cpa_distance) && t.cpa_time > 0) s += fmt::format(" CPA {:.1f} m in {:.1f} s", t.cpa_distance, t.cpa_time);
  if (std::isfinite(t.ttc) && t.ttc < 60) s += fmt::format(" TTC {:.1f} s", t.ttc);
  return s;
}

cv::Mat draw_tracks(const cv::Mat& img, const std::vector<track::TrackOutput>& tracks,
                    const std::vector<std::string>& names) {
  cv::Mat out = img.clone();
  std::vector<BoxLabel> labels;
  labels.reserve(tracks.size());
  for (const auto& t : tracks)
    labels.push_back({cv::Rect2d(t.x1, t.y1, t.x2 - t.x1, t.y2 - t.y1), track_label(t, names), id_colour(t.id)});
  draw_box_labels(out, labels);
  return out;
}

Json track_json(const track::TrackOutput& t, const std::vector<std::string>& names) {
  Json j = Json::object();
  j["id"] = Json(t.id);
  j["class"] = Json(t.cls);
  j["name"] = Json(t.cls >= 0 && t.cls < int(names.size()) ? names[size_t(t.cls)] : std::string());
  j["box"] = Json(std::vector<double>{t.x1, t.y1, t.x2, t.y2});
  j["score"] = Json(t.score);
  if (t.distance >= 0) {
    j["distance"] = Json(t.distance);
    j["distance_sigma"] = Json(t.range_sigma);
    j["range_rate"] = Json(t.range_rate);
  }
  if (t.measured_distance >= 0) j["measured_distance"] = Json(t.measured_distance);
  if (std::isfinite(t.bearing)) {
    j["bearing"] = Json(t.bearing);
    j["bearing_rate"] = Json(t.bearing_rate);
  }
  if (std::isfinite(t.cpa_distance)) {
    j["cpa_distance"] = Json(t.cpa_distance);
    j["cpa_time"] = Json(t.cpa_time);
  }
  if (t.distance >= 0) j["ttc"] = std::isfinite(t.ttc) ? Json(t.ttc) : Json();  // null: not closing in
  j["age"] = Json(t.age);
  return j;
}


}  // namespace

namespace {

// The seqinfo.ini in `folder` or its parent (img1/'s sequence), or "".
std::string seqinfo_file(const std::string& folder) {
  for (const fs::path& dir : {fs::path(folder), fs::path(folder).lexically_normal().parent_path()})
    if (fs::is_regular_file(dir / "seqinfo.ini")) return (dir / "seqinfo.ini").string();
  return "";
}

}  // namespace

bool is_camera_index(const std::string& source) {
  return !source.empty() && source.find_first_not_of("0123456789") == std::string::npos;
}

double sequence_frame_rate(const std::string& folder) {
  const std::string ini = seqinfo_file(folder);
  return ini.empty() ? 0 : track::seqinfo_frame_rate(ini);
}

long sequence_length(const std::string& folder) {
  const std::string ini = seqinfo_file(folder);
  return ini.empty() ? 0 : track::seqinfo_length(ini);
}

std::string sequence_condition(const std::string& folder) {
  const std::string ini = seqinfo_file(folder);
  return ini.empty() ? "" : track::seqinfo_value(ini, "condition").value;
}

std::optional<geometry::Calibration> find_track_calibration(const std::string& flag, const std::string& near,
                                                            const Config& cfg, std::string& used) {
  used.clear();
  if (!flag.empty()) {
    if (!fs::exists(flag)) throw InputError(flag, 0, "--calibration: no such file");
    used = flag;
    return geometry::read_calibration(flag);
  }
  if (!near.empty() && !is_camera_index(near)) {
    const fs::path p = fs::path(near).lexically_normal(), here = fs::is_directory(p) ? p : p.parent_path();
    for (const fs::path& dir : {here, here.parent_path()})
      if (!dir.empty() && fs::exists(dir / "calibration.yaml")) {
        used = (dir / "calibration.yaml").string();
        return geometry::read_calibration(used);
      }
  }
  const std::string data = RunInputs::from_config(cfg).dataset;
  if (!data.empty() && fs::exists(data)) {
    const std::string cal = data::read_dataset_config(data).calibration_path();
    if (!cal.empty() && fs::exists(cal)) {
      used = cal;
      return geometry::read_calibration(cal);
    }
  }
  return std::nullopt;
}

namespace {

// What a run writes, frame by frame: MOT rows, JSON lines, the overlay.
class TrackWriter {
 public:
  TrackWriter(const Predictor& p, double fps, double min_area) : names_(p.names()), fps_(fps), min_area_(min_area) {}
  std::unique_ptr<OverlayVideo> video;
  std::set<int> ids;
  std::vector<track::MotBox> rows;

  TrackWriter(std::vector<std::string> names, double fps, double min_area)
      : names_(std::move(names)), fps_(fps), min_area_(min_area) {}
  /// Frame index `k` (0-based, from its time) with its tracks, as `tracker`
  /// returned them; with track.smooth the files get them smoothed at finish.
  size_t add(long k, const cv::Mat& image, std::vector<track::TrackOutput> tracks, const track::ByteTracker& tracker) {
    tracks.erase(std::remove_if(tracks.begin(), tracks.end(),
                                [&](const auto& t) { return (t.x2 - t.x1) * (t.y2 - t.y1) < min_area_; }),
                 tracks.end());
    if (video && !image.empty()) video->write(draw_tracks(image, tracks, names_));
    const size_t n = tracks.size();
    if (tracker.options().smooth) pending_.push_back({k, tracker.frame(), std::move(tracks)});
    else record(k, tracks);
    return n;
  }
  void record(long k, const std::vector<track::TrackOutput>& tracks) {
    Json frame = Json::object(), arr = Json::array();
    frame["frame"] = Json(k + 1);
    frame["time"] = Json(static_cast<double>(k) / fps_);
    for (const auto& t : tracks) {
      ids.insert(t.id);
      arr.push_back(track_json(t, names_));
      track::MotBox b;
      b.frame = static_cast<int>(k + 1), b.id = t.id, b.cls = t.cls, b.score = t.score;
      b.x = t.x1, b.y = t.y1, b.w = t.x2 - t.x1, b.h = t.y2 - t.y1;
      b.distance = t.distance, b.range_rate = t.distance >= 0 ? t.range_rate : NAN;
      rows.push_back(b);
    }
    frame["tracks"] = Json(arr);
    lines_ += frame.dump() + "\n";
  }
  void finish(TrackSummary& s, track::ByteTracker& tracker) {
    tracker.smooth_tracks();
    for (auto& p : pending_) {
      tracker.smoothed(p.tracks, p.tracker_frame);
      record(p.k, p.tracks);
    }
    pending_.clear();
    track::write_mot_file(s.mot, rows, /*ground_truth=*/false);
    write_file_atomic(s.jsonl, lines_);
    if (video && video->finish(" (tracks.txt and tracks.jsonl are written)")) s.video = video->path();
    s.tracks = static_cast<int>(ids.size());
    s.track_rows = static_cast<long>(rows.size());
  }

 private:
  std::vector<std::string> names_;
  double fps_, min_area_;
  std::string lines_;
  struct Pending {
    long k;
    int tracker_frame;
    std::vector<track::TrackOutput> tracks;
  };
  std::vector<Pending> pending_;  // track.smooth: written at finish
};

// The tracker of a run: the ground filter with the calibration (scaled to the
// frames' size; a size it does not scale to is an error naming the file) when
// track.filter allows it.
track::ByteTracker make_tracker(const Config& cfg, double fps, const std::string& calibration_flag,
                                const std::string& near, cv::Size frame, TrackSummary& s) {
  auto opt = track::TrackerOptions::from_config(cfg);
  std::optional<geometry::Camera> camera;
  if (opt.filter != "range") {
    if (auto cal = find_track_calibration(calibration_flag, near, cfg, s.calibration)) {
      try {
        if (frame.width > 0 && (frame.width != cal->width || frame.height != cal->height))
          *cal = cal->scaled(frame.width, frame.height);
      } catch (const std::exception& e) {
        throw InputError(s.calibration, 0, fmt::format("does not fit the {}x{} frames: {}", frame.width, frame.height, e.what()));
      }
      camera = cal->camera();
    } else if (opt.filter == "auto") {
      spdlog::info("track: no calibration found (--calibration, the sequence's calibration.yaml or the dataset's): "
                   "filtering the range alone");
    }
  }
  if (!camera) s.calibration.clear();
  track::ByteTracker t(opt, fps, camera);
  s.filter = t.filter();
  return t;
}

// (An undecodable frame of a folder shows as a gap in the times: counted as dropped.)
void summarise_gaps(const std::string& source, const FrameSource& src, TrackSummary& s) {
  if (src.total > 0 && s.frames + s.duplicated + src.unreadable < src.total)
    s.warnings.push_back(fmt::format("{}: read {} of the {} frames its header announces (truncated or damaged)", source,
                                     s.frames + s.duplicated, src.total));
  if (s.dropped)
    s.warnings.push_back(
        fmt::format("{} frame(s) missing (timestamp gaps or undecodable): the tracker stepped over them", s.dropped));
  if (s.duplicated) s.warnings.push_back(fmt::format("{} duplicated frame(s) (repeated timestamps) skipped", s.duplicated));
  for (const auto& w : s.warnings) spdlog::warn("{}", w);
}

}  // namespace

namespace {

// --fps (0: not given), else track.fps (0: not set); either, when set, a frame rate.
double frame_rate_setting(const TrackRunOptions& opt, const Config& cfg) {
  if (opt.fps != 0) {
    track::check_frame_rate(opt.fps, "--fps");
    return opt.fps;
  }
  const double c = cfg.get<double>("track.fps");
  if (c != 0) track::check_frame_rate(c, "track.fps");
  return c;
}

// Detections per frame; a frame past the sequence's seqLength is an error naming the line.
std::map<int, std::vector<eval::Detection>> detections_by_frame(const std::vector<track::MotBox>& boxes,
                                                                 const std::string& file, long length, int& last) {
  std::map<int, std::vector<eval::Detection>> frames;
  last = 0;
  for (const auto& b : boxes) {
    if (length > 0 && b.frame > length)
      throw InputError(file, b.line, fmt::format("frame {} is past the sequence's {} frames (seqLength)", b.frame, length));
    eval::Detection d;
    d.x1 = b.x, d.y1 = b.y, d.x2 = b.x + b.w, d.y2 = b.y + b.h;
    d.score = b.score, d.cls = b.cls, d.distance = b.distance;
    frames[b.frame].push_back(d);
    last = std::max(last, b.frame);
  }
  return frames;
}

}  // namespace

TrackSummary track_source(Predictor& p, const Config& cfg, const std::string& source, const std::string& out_dir,
                          const TrackRunOptions& opt) {
  const double setting = frame_rate_setting(opt, cfg);
  auto src = open_source(source, setting, setting > 0 ? setting : 10.0);
  TrackSummary s;
  s.fps = src->fps, s.out_dir = out_dir, s.mot = out_dir + "/tracks.txt", s.jsonl = out_dir + "/tracks.jsonl";
  make_dirs(out_dir);
  std::optional<track::ByteTracker> tracker;  // made on the first frame: the calibration scales to its size
  TrackWriter out(p, src->fps, cfg.get<double>("track.min_box_area"));
  if (opt.save_video) out.video = std::make_unique<OverlayVideo>(out_dir + "/" + src->stem + ".mp4", src->fps);
  std::unique_ptr<ProgressBar> bar;
  if (opt.progress) bar = std::make_unique<ProgressBar>("track", std::max<int64_t>(src->total, 1), "frame");
  InterruptGuard interrupts;  // a camera runs until Ctrl-C
  double tracker_s = 0;
  long last = -1;  // frame index (from the time) of the last frame tracked
  const auto t0 = std::chrono::steady_clock::now();
  Frame f;
  while (!interrupt_signal() && (opt.max_frames <= 0 || s.frames < opt.max_frames) && src->next(f)) {
    const long k = std::lround(f.time * src->fps);
    if (k <= last) {  // the same time again: a duplicated frame
      ++s.duplicated;
      continue;
    }
    const auto dets = p.predict(f.image);
    if (!tracker) tracker.emplace(make_tracker(cfg, src->fps, opt.calibration, source, f.image.size(), s));
    const auto ts = std::chrono::steady_clock::now();
    for (long gap = last + 1; gap < k; ++gap) tracker->update({});  // dropped frames: time passes
    s.dropped += std::max(0L, k - last - 1);
    auto tracks = tracker->update(dets);
    tracker_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
    last = k;
    const size_t n = out.add(k, f.image, std::move(tracks), *tracker);
    s.detections += static_cast<long>(dets.size());
    ++s.frames;
    if (bar) bar->update(1, fmt::format("{} tracks", n));
  }
  if (bar) bar->finish();
  if (s.frames == 0) throw InputError(source, 0, "no frame could be read (damaged or empty source)");
  s.gated = tracker->gated(), s.gate_resets = tracker->gate_resets();
  summarise_gaps(source, *src, s);
  out.finish(s, *tracker);
  s.tracker_ms_per_frame = 1e3 * tracker_s / static_cast<double>(s.frames);
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s;
}

TrackSummary track_detections(const std::string& detections, const Config& cfg, const std::string& out_dir,
                              const TrackRunOptions& opt) {
  const auto boxes = track::read_mot_detections(detections);
  const fs::path seq = fs::path(detections).parent_path().parent_path();
  int last = 0;
  const auto frames = detections_by_frame(boxes, detections, seq.empty() ? 0 : sequence_length(seq.string()), last);
  if (last == 0) throw InputError(detections, 0, "no detections to track");
  double fps = frame_rate_setting(opt, cfg);
  if (fps <= 0 && !seq.empty()) fps = sequence_frame_rate(seq.string());
  if (fps <= 0) fps = 10;
  TrackSummary s;
  s.fps = fps, s.out_dir = out_dir, s.mot = out_dir + "/tracks.txt", s.jsonl = out_dir + "/tracks.jsonl";
  make_dirs(out_dir);
  track::ByteTracker tracker = make_tracker(cfg, fps, opt.calibration, detections, cv::Size(), s);
  TrackWriter out(std::vector<std::string>{}, fps, cfg.get<double>("track.min_box_area"));
  const auto t0 = std::chrono::steady_clock::now();
  for (int f = 1; f <= last; ++f) {
    const auto it = frames.find(f);
    const std::vector<eval::Detection> none;
    const auto& dets = it == frames.end() ? none : it->second;
    out.add(f - 1, cv::Mat(), tracker.update(dets), tracker);
    s.detections += static_cast<long>(dets.size());
    ++s.frames;
  }
  out.finish(s, tracker);
  s.gated = tracker.gated(), s.gate_resets = tracker.gate_resets();
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  s.tracker_ms_per_frame = 1e3 * s.seconds / static_cast<double>(s.frames);
  return s;
}

void check_fps_flag(double fps, const std::string& flag) { track::check_frame_rate(fps, flag); }

}  // namespace omnidist::engine
