// `omnidist track`; `omnidist track --help` lists the flags declared below, then kMore.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <filesystem>

#include "cli.hpp"
#include "track_command.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/engine/predictor.hpp"
#include "omnidist/engine/predictor_loading.hpp"
#include "omnidist/engine/track_source.hpp"

namespace {

using namespace omnidist;
namespace fs = std::filesystem;

void log_filter(const engine::TrackSummary& s) {
  if (s.filter == "ground")
    spdlog::info("distance filter: ground plane ({}); {} measurement(s) outside the gate, {} track restart(s)",
                 s.calibration, s.gated, s.gate_resets);
  else
    spdlog::info("distance filter: range only");
}

}  // namespace

int omnidist::cli::run_tracking(engine::LoadedPredictor& lp, const std::string& weights, const std::string& source,
                                const std::string& out_flag, const engine::TrackRunOptions& o) {
  const std::string out = out_flag.empty() ? engine::default_detect_dir(weights, "track") : out_flag;
  const auto s = engine::track_source(*lp.predictor, lp.cfg, source, out, o);
  spdlog::info("{} frame(s) at {:g} fps, {} detection(s), {} track(s) in {:.1f} s (tracker {:.2f} ms/frame); {}{} in {}",
               s.frames, s.fps, s.detections, s.tracks, s.seconds, s.tracker_ms_per_frame, "tracks.txt, tracks.jsonl",
               s.video.empty() ? "" : ", " + fs::path(s.video).filename().string(), s.out_dir);
  log_filter(s);
  return 0;
}

namespace {

int run_track(cli::Args& a) {
  std::string weights, source, out_flag, data_flag;
  std::optional<double> conf;
  std::optional<std::string> distance, precision;
  engine::TrackRunOptions o;
  bool no_video = false;
  std::string detections;
  a.option("--weights", weights, "checkpoint (.ckpt) or exported model (.onnx)");
  a.option("--source", source, "a video, a folder of frames (a MOTChallenge img1/) or a camera index");
  a.option("--detections", detections, "track these detections instead (MOT det.txt rows with a distance column; no --weights/--source)");
  a.option("--out", out_flag, "output folder (default: track/ next to the weights; track2, ... when taken)");
  a.option("--conf", conf, "detector confidence threshold (sets detect.conf; keep it below track.low_thresh)");
  a.option("--distance", distance, "learned | geometric | depth-model (sets eval.distance)");
  a.option("--data", data_flag, "DATASET.yaml: class names, and the calibration the estimators need");
  a.option("--calibration", o.calibration, "calibration.yaml for the ground filter (default: the sequence's, else the dataset's)");
  std::optional<double> fps;
  a.option("--fps", fps, "frames per second (a folder's, or a video's when it records none; sets track.fps)");
  a.option("--max-frames", o.max_frames, "stop after this many frames (0: all; a camera runs until Ctrl-C)");
  a.flag("--no-video", no_video, "write tracks.txt and tracks.jsonl only");
  a.option("--precision", precision, "auto | fp32 | bf16 | fp16 | int8 (sets precision)");
  a.operands();
  a.parse();
  o.save_video = !no_video;
  if (fps) {
    engine::check_fps_flag(*fps, "--fps");
    o.fps = *fps;
  }
  std::vector<std::string> overrides = a.overrides();
  // ByteTrack's second stage needs the low-score detections: detect.conf
  // defaults to the tracker's low threshold unless given.
  overrides.insert(overrides.begin(), cli::kTrackConf);
  if (conf) overrides.push_back(fmt::format("detect.conf={}", *conf));
  if (distance) overrides.push_back("eval.distance=" + *distance);
  if (precision) overrides.push_back("precision=" + *precision);
  if (!detections.empty()) {
    if (!weights.empty() || !source.empty()) throw Error("track: --detections replaces --weights and --source");
    if (out_flag.empty()) throw Error("track --detections: give --out");
    const auto s = engine::track_detections(detections, Config::defaults(overrides), out_flag, o);
    spdlog::info("{} frame(s) at {:g} fps, {} detection(s), {} track(s); tracks.txt, tracks.jsonl in {}", s.frames, s.fps,
                 s.detections, s.tracks, s.out_dir);
    log_filter(s);
    return 0;
  }
  if (weights.empty() || source.empty()) throw Error("track: give --weights and --source (or --detections)");
  if (!engine::is_camera_index(source) && !fs::exists(source)) throw InputError(source, 0, "--source: no such file, folder or camera index");
  auto lp = engine::load_predictor(weights, overrides, data_flag);
  return cli::run_tracking(lp, weights, source, out_flag, o);
}

const char* const kMore = R"(
Tracks with ByteTrack's two-stage association and filters each track's
distance (track.* settings, docs/tracking.md): on the ground plane, from the
distance and the box's azimuth, when a calibration is known (track.filter).
Writes the overlay video (id, class, metres ± sigma, range rate in m/s, the
closest approach and time to collision), tracks.txt (MOTChallenge rows with
the distance and range rate as extra columns) and tracks.jsonl.
Score it with `omnidist eval-track --gt SEQUENCE --tracks OUT`.
)";
}  // namespace

OD_COMMAND(track, "track objects with their distance through a video, a folder of frames or a camera", kMore, run_track);
