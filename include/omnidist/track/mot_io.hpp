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
// id ≥ 0 and a frame ≥ 1.
#include <string>
#include <vector>

#include "omnidist/track/mot_metrics.hpp"

namespace omnidist::track {

/// Boxes in file order. A malformed line (too few columns, a column that is
/// not a number, a non-integer frame or id, a non-finite or negative-sized
/// box), an id < 0 or a frame < 1 is an omnidist::InputError naming file:line.
std::vector<MotBox> read_mot_file(const std::string& path, bool ground_truth);

/// Detections to track (MOTChallenge det.txt with OmniDist's distance
/// column): the tracker-results layout, ids -1 (any id is read and unused).
std::vector<MotBox> read_mot_detections(const std::string& path);
/// The reader of both: `need_id` refuses ids < 0.
std::vector<MotBox> read_mot_lines(const std::string& path, bool ground_truth, bool need_id);

/// Writes `boxes` in the layout above (numbers in their shortest exact form,
/// so reading gives the same floats back), atomically. The range rate column
/// is written on lines whose range rate is finite.
void write_mot_file(const std::string& path, const std::vector<MotBox>& boxes, bool ground_truth);

}  // namespace omnidist::track
