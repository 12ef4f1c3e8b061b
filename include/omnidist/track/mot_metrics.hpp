#pragma once
// Multi-object tracking metrics by their published definitions, computed as
// TrackEval computes them (trackeval/metrics/clear.py, identity.py, hota.py),
// so figures compare with MOTChallenge and KITTI leaderboards:
//   CLEAR MOT (Bernardin & Stiefelhagen 2008): per frame, gt ↔ track pairs of
//     IoU ≥ threshold by an optimal assignment that first keeps the previous
//     frame's pairs, then maximises the IoU. MOTA = (TP − FP − IDSW) / GT,
//     MOTP = mean IoU of the pairs; MT / PT / ML: tracked in > 80 %, ≥ 20 %,
//     < 20 % of its frames; Frag: times a gt track is picked up again after
//     a frame it was not matched in.
//   Identity (Ristani et al. 2016): one gt id ↔ track id bijection for the
//     whole sequence, the one with the most frames where the pair overlaps by
//     IoU ≥ threshold; IDF1 = IDTP / (IDTP + (IDFP + IDFN) / 2).
//   HOTA (Luiten et al. 2021): for α = 0.05, 0.10, …, 0.95 a per-frame
//     assignment that maximises IoU × the pair's global (whole-sequence)
//     alignment, pairs of IoU ≥ α; DetA = TP / (TP + FN + FP), AssA = the TP-
//     weighted mean of each pair's TPA / (TPA + FNA + FPA), HOTA_α =
//     √(DetA_α · AssA_α); the reported HOTA, DetA, AssA and LocA are means
//     over the 19 α.
// Boxes are matched class-agnostically: to score one class, pass only its
// boxes (TrackEval's MOT17 pedestrian setting keeps gt of class 1 and drops
// gt marked "do not consider", which read_mot_file does too; it also removes
// tracker boxes on distractor classes, which is not done here). Ids are
// relabelled per sequence; the same id twice in one frame is an error.
#include <cmath>
#include <vector>

namespace omnidist::track {

struct MotBox { int frame = 0; int id = -1; float x = 0, y = 0, w = 0, h = 0; float score = 1; int cls = 0; float distance = -1; float range_rate = NAN; long line = 0; /* of its file; 0: not read from one */ };
/// One sequence: ground truth and tracker output, per frame (frames 1..n; a frame may be empty).
/// frames = 0: the last frame with a box; otherwise a box past it is an error.
struct MotSequence { int frames = 0; std::vector<MotBox> gt, tracks; };

/// CLEAR MOT; gt = number of gt boxes (TP + FN).
struct ClearMetrics { double mota = 0, motp = 0; long tp = 0, fp = 0, fn = 0, idsw = 0, gt = 0; long mt = 0, pt = 0, ml = 0, frag = 0; };
struct IdentityMetrics { double idf1 = 0, idp = 0, idr = 0; long idtp = 0, idfp = 0, idfn = 0; };
/// hota, deta, assa, loca: means over `alphas` of the per-α values.
struct HotaMetrics { double hota = 0, deta = 0, assa = 0, loca = 0; std::vector<double> alphas, hota_alpha, deta_alpha, assa_alpha; };
struct MotMetrics { ClearMetrics clear; IdentityMetrics identity; HotaMetrics hota; };

/// IoU similarity of boxes (x,y,w,h; MOTChallenge 2D boxes). CLEAR/Identity threshold 0.5 (TrackEval's default).
MotMetrics evaluate_mot(const MotSequence& seq, double threshold = 0.5);
/// The same over several sequences, combined as TrackEval combines sequences (sums of counts; HOTA per alpha from summed TP/FN/FP and AssA weighted by TP).
MotMetrics evaluate_mot(const std::vector<MotSequence>& seqs, double threshold = 0.5);

}  // namespace omnidist::track
