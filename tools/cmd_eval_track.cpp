// `omnidist eval-track`; `omnidist eval-track --help` lists the flags declared below, then kMore.
#include <spdlog/spdlog.h>

#include <cstdio>

#include "cli.hpp"
#include "omnidist/engine/track_eval_command.hpp"

namespace {

using namespace omnidist;

int run_eval_track(cli::Args& a) {
  engine::TrackEvalRequest r;
  a.option("--gt", r.gt, "ground truth: a MOTChallenge sequence folder (gt/gt.txt) or the file")->required();
  a.option("--tracks", r.tracks, "a track run folder (tracks.txt, tracks.jsonl) or a MOT file")->required();
  a.option("--out", r.out, "metrics file (default: metrics.json in the tracks' folder)");
  a.option("--bins", r.bins, "distance-bin edges in metres, e.g. 0,4,8,12");
  a.option("--iou", r.iou, "IoU a track needs with a ground-truth box to match it (MOT metrics and distances)");
  a.parse();
  const auto o = engine::evaluate_tracks(r);
  std::fputs(o.text.c_str(), stdout);
  spdlog::info("wrote {}", o.metrics_path);
  return 0;
}

const char* const kMore = R"(
MOTA, IDF1 and HOTA by TrackEval's definitions, ID switches, and the
distance errors of the tracked range against each frame's own estimate on
the same matched pairs (those with a per-frame distance in tracks.jsonl;
overall, per --bins as eval bins distances, and per ground-truth class), the
range-rate error where the ground truth has one, and for objects that pass
the camera their range-rate error and the error of the predicted time to
closest approach (docs/tracking.md).
)";
}  // namespace

OD_COMMAND_NAMED(eval_track, "eval-track", "score tracks against MOTChallenge ground truth: MOTA, IDF1, HOTA and distance errors", kMore, run_eval_track);
