#pragma once
// Tracking with a loaded detector, shared by `omnidist track` and its
// Ultralytics-style alias `omnidist detect --track`.
#include <string>

#include "omnidist/engine/predictor_loading.hpp"
#include "omnidist/engine/track_source.hpp"

namespace omnidist::cli {

/// The override `track` puts first: ByteTrack's second stage needs the
/// low-score detections, so detect.conf is the tracker's low threshold unless given.
inline const char* kTrackConf = "detect.conf=0.1";

/// Tracks `source` (a video, a folder of frames or a camera index) into
/// `out_flag` (default: track/ next to the weights) and logs the summary.
int run_tracking(engine::LoadedPredictor& lp, const std::string& weights, const std::string& source,
                 const std::string& out_flag, const engine::TrackRunOptions& o);

}  // namespace omnidist::cli
