#pragma once
// `omnidist track`: detections of each frame of a video, a folder of frames
// or a camera go through the ByteTrack-style tracker (track/byte_tracker.hpp),
// which also filters each object's distance. Writes to the output folder:
//   <stem>.mp4     the overlay video: id, class, filtered metres ± σ and the
//                  range rate (m/s, negative = approaching) per track
//   tracks.txt     MOTChallenge rows (frame, id, x, y, w, h, score, -1, -1,
//                  -1) plus the filtered distance and the range rate (track/mot_io.hpp)
//   tracks.jsonl   one line per frame: its index, time (s) and tracks
// Time comes from the video's fps (`fps` overrides it; a folder needs it,
// else 10, or a MOTChallenge seqinfo.ini beside/above it gives frameRate).
// A video without an fps is an error naming it; frames whose timestamps
// jump (dropped) make the tracker step over the gap; repeated timestamps
// (duplicated frames) are skipped; both are counted in the summary.
//
//   auto lp = load_predictor("best.ckpt", {}, "");
//   track::ByteTracker t(track::TrackerOptions::from_config(lp.cfg), fps);
//   auto s = track_source(*lp.predictor, lp.cfg, "video.mp4", "runs/track");
#include <optional>
#include <string>
#include <vector>

#include "omnidist/core/config.hpp"
#include "omnidist/engine/predictor.hpp"
#include "omnidist/geometry/calibration.hpp"

namespace omnidist::engine {

/// Error naming `flag` unless `fps` is a usable frame rate (track/mot_io.hpp: finite, within its range).
void check_fps_flag(double fps, const std::string& flag);

struct TrackRunOptions {
  double fps = 0;         ///< > 0: the frame rate to use (else the video's, or track.fps for frames)
  bool save_video = true;
  bool progress = true;
  long max_frames = 0;    ///< > 0: stop after this many frames (a camera runs until then or Ctrl-C)
  /// The camera's calibration.yaml for the ground filter; "": the one of the
  /// sequence (calibration.yaml beside or above the frames or det/), else the dataset's.
  std::string calibration;
};

struct TrackSummary {
  long frames = 0, detections = 0, track_rows = 0;
  int tracks = 0;                 ///< distinct ids
  long dropped = 0, duplicated = 0;  ///< frames missing (timestamp gaps) and repeated (skipped)
  double fps = 0, seconds = 0;
  double tracker_ms_per_frame = 0;   ///< the tracker's own time (without the detector)
  std::string filter;                ///< the distance filter used: ground | range
  std::string calibration;           ///< the calibration file it used ("" for none)
  long gated = 0, gate_resets = 0;   ///< ground-filter measurements outside the gate, restarts
  std::string out_dir, mot, jsonl, video;
  std::vector<std::string> warnings;
};

/// `source`: a video file, a folder of frames (sorted by name) or a camera
/// index ("0"). `cfg`: track.* and the run's settings.
TrackSummary track_source(Predictor& p, const Config& cfg, const std::string& source, const std::string& out_dir,
                          const TrackRunOptions& opt = {});

/// Tracking precomputed detections (MOTChallenge's public-detection way;
/// track/mot_io.hpp read_mot_detections: frame,-1,x,y,w,h,score,-1,-1,-1,
/// distance) instead of a detector: the same tracker and the same
/// tracks.txt / tracks.jsonl (no overlay: there are no images). fps from
/// `opt.fps`, track.fps, or the seqinfo.ini of the sequence the file sits in
/// (SEQ/det/det.txt), else 10.
TrackSummary track_detections(const std::string& detections, const Config& cfg, const std::string& out_dir,
                              const TrackRunOptions& opt = {});

/// The calibration for the ground filter: `flag` (a file), else the
/// calibration.yaml of the sequence at `near` (that folder or its parent),
/// else the dataset's (`data.dataset` of cfg, when it names one); the path in
/// `used`. nullopt when there is none.
std::optional<geometry::Calibration> find_track_calibration(const std::string& flag, const std::string& near,
                                                            const Config& cfg, std::string& used);

/// A `--source` of digits only: a camera index.
bool is_camera_index(const std::string& source);

/// The frame rate of a folder of frames: its MOTChallenge seqinfo.ini
/// (`frameRate`, in the folder or its parent), else 0; InputError naming the
/// file and line for one that is not a frame rate (nan, -5).
double sequence_frame_rate(const std::string& folder);
/// Its seqLength, else 0 (InputError naming the file and line for a bad one).
long sequence_length(const std::string& folder);
/// Its `condition` (steady | dynamic for synthetic boat sequences), else "".
std::string sequence_condition(const std::string& folder);

}  // namespace omnidist::engine
