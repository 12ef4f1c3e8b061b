#pragma once
// Scoring a tracker run on a ground-truth sequence: the MOT metrics (MOTA,
// IDF1, HOTA; track/mot_metrics.hpp) and the distance errors of the tracked
// range against the per-frame estimate on the same objects. Per frame, the
// tracks are matched to the ground truth by IoU (≥ 0.5, maximum total IoU);
// a matched pair with a known true distance d contributes |d̂ − d| for the
// track's filtered range and for the detection's own distance of that frame
// (`measured`), their confidence-weighted relative errors (W.Err, as the
// paper's tables: Σ c·|d̂ − d|/d / Σ c), and, where the ground truth gives a
// range rate, |ḋ̂ − ḋ|. Per distance bin of the true distance and per class
// of the ground truth as well, and for objects that pass the camera the
// range-rate error and the error of the predicted time to closest approach.
//
//   auto r = evaluate_tracks(read_mot_file(gt, true), read_mot_file(trk, false), measured, {0, 4, 8, 12});
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "omnidist/core/json_io.hpp"
#include "omnidist/track/mot_metrics.hpp"

namespace omnidist::track {

/// Errors of one estimate (tracked or per-frame) over matched pairs.
struct DistanceError {
  long n = 0;
  double abs_sum = 0, w_num = 0, w_den = 0;
  void add(double estimate, double truth, double confidence);
  double abs_err() const;  ///< mean |d̂ − d| (m); NaN without pairs
  double w_err() const;    ///< Σ c·|d̂ − d|/d / Σ c
};

/// Mean absolute error of a rate or a time (m/s, s).
struct MeanError {
  long n = 0;
  double abs_sum = 0;
  void add(double estimate, double truth);
  double abs_err() const;  ///< NaN without pairs
};

struct TrackDistanceBin {
  double lo = 0, hi = 0;
  DistanceError tracked, per_frame;
  MeanError rate;
};

/// The distance errors of the pairs whose ground truth has one class.
struct TrackClassResult {
  int cls = 0;
  DistanceError tracked, per_frame;
  std::vector<TrackDistanceBin> bins;
  MeanError rate;
};

struct TrackEvalResult {
  MotMetrics mot;
  DistanceError tracked, per_frame;  ///< overall
  std::vector<TrackDistanceBin> bins;
  std::vector<TrackClassResult> classes;  ///< by the ground truth's class, ascending
  long rate_n = 0;
  double rate_abs_sum = 0;  ///< Σ |ḋ̂ − ḋ| (m/s)
  double rate_abs_err() const;
  long matched = 0;     ///< matched (track, ground truth) pairs over all frames
  long unmeasured = 0;  ///< of these, pairs left out of the distance errors: no per-frame distance
  /// Objects that pass the camera (their true range falls to a minimum inside
  /// their track and rises again, by at least 1 m on each side): their range-
  /// rate error, and the error of the tracks' time to closest approach (s) in
  /// the frames before it (tracks.jsonl `cpa_time` against the truth's).
  long passing_objects = 0;
  MeanError passing_rate, tcpa;
  /// metrics.json: {"mot": {...}, "distance": {"tracked": …, "per_frame": …, "bins": […], "classes": […]},
  /// "range_rate": …, "passing": …}
  Json to_json() const;
};

/// What a tracks.jsonl adds to tracks.txt, per (frame, track id).
struct TrackFrameValues {
  std::map<std::pair<int, int>, float> measured;  ///< measured_distance: the per-frame estimate
  std::map<std::pair<int, int>, float> cpa_time;  ///< cpa_time (s)
};

/// `measured`: the per-frame distance of each (frame, track id) (tracks.jsonl
/// `measured_distance`); when it is not empty, only the pairs that have one
/// enter the distance errors (tracked and per-frame on the same pairs),
/// otherwise every pair enters the tracked error. `edges`: distance-bin edges
/// (ascending; empty = no bins), a distance binned by eval's rule
/// (eval::distance_bin). `cpa_time` and `fps` (> 0) give the closest-approach
/// time error of passing objects.
TrackEvalResult evaluate_tracks(const std::vector<MotBox>& gt, const std::vector<MotBox>& tracks,
                                const std::map<std::pair<int, int>, float>& measured,
                                const std::vector<double>& edges, double iou = 0.5,
                                const std::map<std::pair<int, int>, float>& cpa_time = {}, double fps = 0);

/// The same from files: `gt` a MOTChallenge sequence folder (gt/gt.txt, and
/// seqinfo.ini for the frame rate and length) or the file; `tracks` a `track`
/// run folder (tracks.txt and, for the per-frame distances, tracks.jsonl) or a
/// MOT file of any tracker. `iou` must be in (0, 1]; a box in a frame past
/// seqinfo.ini's seqLength is an InputError naming its file and line.
TrackEvalResult evaluate_track_files(const std::string& gt, const std::string& tracks,
                                     const std::vector<double>& edges, double iou = 0.5);

/// (frame, id) → measured_distance from a tracks.jsonl; InputError naming the
/// file and line for a malformed one.
std::map<std::pair<int, int>, float> read_measured_distances(const std::string& jsonl);
/// measured_distance and cpa_time of a tracks.jsonl (empty maps when there is no file).
TrackFrameValues read_track_frame_values(const std::string& jsonl);

}  // namespace omnidist::track
