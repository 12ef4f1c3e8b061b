#pragma once
// `omnidist eval-track`: tracks scored against MOTChallenge ground truth
// (track/track_eval.hpp): metrics.json, and the terminal's summary of the
// MOT metrics and the distance errors.
#include <string>

namespace omnidist::engine {

struct TrackEvalRequest {
  std::string gt;      ///< a MOTChallenge sequence folder (gt/gt.txt) or the file
  std::string tracks;  ///< a track run folder (tracks.txt, tracks.jsonl) or a MOT file
  std::string out;     ///< metrics file ("": metrics.json in the tracks' folder)
  std::string bins;    ///< distance-bin edges in metres, "0,4,8,12" (Error naming --bins otherwise)
  double iou = 0.5;    ///< IoU a track needs with a ground-truth box to match it
};
struct TrackEvalOutcome {
  std::string metrics_path;
  std::string text;  ///< MOTA / IDF1 / HOTA, the distance errors overall, per bin and per class
};
TrackEvalOutcome evaluate_tracks(const TrackEvalRequest& r);

}  // namespace omnidist::engine
