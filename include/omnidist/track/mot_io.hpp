#pragma once
// MOTChallenge text files, one box per line, comma-separated, 1-based frames,
// boxes as left, top, width, height in pixels. OmniDist appends the distance
// in metres (-1: unknown) and, where known, the range rate in m/s (positive:
// moving away); readers of plain MOTChallenge files ignore the extra columns.
//
//   ground truth (MOT17 gt.txt):
//     frame,id,x,y,w,h,consider,class,visibility[,distance[,range_rate]]
//       consider: 1 = scored, 0 = not (TrackEval's zero-marked boxes): such
//       lines are skipped on reading. visibility is not kept (written as 1).
//   tracker results:
//     frame,id,x,y,w,h,conf,-1,-1,-1[,distance[,range_rate]]
//       conf → MotBox::score; columns 8-10 (world x, y, z in MOT15) are not
//       read; these files carry no class (read as 0).
//
// Columns past the sixth may be left off (consider / conf read as 1, distance
// as -1, range rate as NaN). Blank lines are skipped. Every line needs an
// id ≥ 0 and a frame in [1, kMaxFrame]; box values within ±kMaxPixels; a
// finite score (detections: in [0, 1]); a distance ≥ 0, or -1 (unknown); a
// finite range rate. An id twice in one frame is an error naming both lines.
#include <string>
#include <vector>

#include "omnidist/track/mot_metrics.hpp"

namespace omnidist::track {

/// The largest frame number read (ten million: a day at more than 100 fps);
/// anything larger is a mistake, not a sequence.
constexpr int kMaxFrame = 10000000;
/// The largest |x|, |y|, w or h of a box (px).
constexpr double kMaxPixels = 1e6;
/// Frame rates a sequence or `--fps` may have (frames per second).
constexpr double kMinFrameRate = 1e-3, kMaxFrameRate = 1e5;

/// Boxes in file order (MotBox::line: the line each came from). A malformed line (too few columns, a column that is
/// not a number, a non-integer frame or id, a non-finite or negative-sized
/// box), an id < 0 or a frame < 1 is an omnidist::InputError naming file:line.
std::vector<MotBox> read_mot_file(const std::string& path, bool ground_truth);

/// Detections to track (MOTChallenge det.txt with OmniDist's distance
/// column): the tracker-results layout, ids -1 (any id is read and unused),
/// column 8 the class index when it is >= 0 (MOTChallenge writes -1 there:
/// class 0).
std::vector<MotBox> read_mot_detections(const std::string& path);
/// The reader of both: `need_id` refuses ids < 0.
std::vector<MotBox> read_mot_lines(const std::string& path, bool ground_truth, bool need_id);

/// A key of a MOTChallenge seqinfo.ini: its value (trimmed) and line; line 0
/// when the key is absent, `found` false when the file is.
struct SeqInfoValue {
  bool found = false;
  std::string value;
  long line = 0;
};
SeqInfoValue seqinfo_value(const std::string& ini, const std::string& key);
/// frameRate of the file: 0 when absent; an InputError naming the file and
/// line when it is not a number in [kMinFrameRate, kMaxFrameRate].
double seqinfo_frame_rate(const std::string& ini);
/// seqLength: 0 when absent; an InputError naming the file and line when it
/// is not a whole number in [1, kMaxFrame].
long seqinfo_length(const std::string& ini);
/// A frame rate given on the command line or in track.fps: finite and in
/// [kMinFrameRate, kMaxFrameRate], else an omnidist::Error naming `what`.
void check_frame_rate(double fps, const std::string& what);

/// Writes `boxes` in the layout above (numbers in their shortest exact form,
/// so reading gives the same floats back), atomically. The range rate column
/// is written on lines whose range rate is finite.
void write_mot_file(const std::string& path, const std::vector<MotBox>& boxes, bool ground_truth);

}  // namespace omnidist::track
