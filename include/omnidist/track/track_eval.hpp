#pragma once
// Scoring a tracker run on a ground-truth sequence: the MOT metrics (MOTA,
// IDF1, HOTA; track/mot_metrics.hpp) and the distance errors of the tracked
// range against the per-frame estimate on the same objects. Per frame, the
// tracks are matched to the ground truth by IoU (≥ 0.5, maximum total IoU);
// a matched pair with a known true distance d contributes |d̂ − d| for the
// track's filtered range and for the detection's own distance of that frame
// (`measured`), their confidence-weighted relative errors (W.Err, as the
// paper's tables: Σ c·|d̂ − d|/d / Σ c), and, where the ground truth gives a
// range rate, |ḋ̂ − ḋ|. Per distance bin of the true distance as well.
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

struct TrackDistanceBin {
  double lo = 0, hi = 0;
  DistanceError tracked, per_frame;
};

struct TrackEvalResult {
  MotMetrics mot;
  DistanceError tracked, per_frame;  ///< overall
  std::vector<TrackDistanceBin> bins;
  long rate_n = 0;
  double rate_abs_sum = 0;  ///< Σ |ḋ̂ − ḋ| (m/s)
  double rate_abs_err() const;
  long matched = 0;  ///< matched (track, ground truth) pairs over all frames
  /// metrics.json: {"mot": {...}, "distance": {"tracked": …, "per_frame": …, "bins": […]}, "range_rate": …}
  Json to_json() const;
};

/// `measured`: the per-frame distance of each (frame, track id) (tracks.jsonl
/// `measured_distance`); pairs without one count for the tracked error only
/// when `measured` is empty. `edges`: distance-bin edges (ascending; empty =
/// no bins).
TrackEvalResult evaluate_tracks(const std::vector<MotBox>& gt, const std::vector<MotBox>& tracks,
                                const std::map<std::pair<int, int>, float>& measured,
                                const std::vector<double>& edges, double iou = 0.5);

/// The same from files: `gt` a MOTChallenge sequence folder (gt/gt.txt) or
/// the file; `tracks` a `track` run folder (tracks.txt and, for the
/// per-frame distances, tracks.jsonl) or a MOT file of any tracker.
TrackEvalResult evaluate_track_files(const std::string& gt, const std::string& tracks,
                                     const std::vector<double>& edges, double iou = 0.5);

/// (frame, id) → measured_distance from a tracks.jsonl; InputError naming the
/// file and line for a malformed one.
std::map<std::pair<int, int>, float> read_measured_distances(const std::string& jsonl);

}  // namespace omnidist::track
