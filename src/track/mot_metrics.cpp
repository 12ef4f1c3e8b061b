#include "omnidist/track/mot_metrics.hpp"

#include <algorithm>
#include <array>
#include <cfloat>
#include <limits>
#include <numeric>
#include <unordered_map>

#include "omnidist/core/error.hpp"
#include "omnidist/track/linear_assignment.hpp"

namespace omnidist::track {
namespace {

// TrackEval's tolerance (np.finfo('float').eps) on thresholds and areas.
constexpr double kEps = DBL_EPSILON;
constexpr int kAlphas = 19;
using AlphaArray = std::array<double, kAlphas>;

/// α_k as numpy's arange(0.05, 0.99, 0.05) computes it (start + k · step), so
/// the comparisons with IoU round as TrackEval's do.
double alpha(int k) { return 0.05 + k * 0.05; }

/// IoU of two x,y,w,h boxes with TrackEval's guards: a box or a union of no
/// area (≤ eps) overlaps nothing.
double box_iou(const MotBox& a, const MotBox& b) {
  const double ax1 = double(a.x) + a.w, ay1 = double(a.y) + a.h;
  const double bx1 = double(b.x) + b.w, by1 = double(b.y) + b.h;
  const double iw = std::max(std::min(ax1, bx1) - std::max<double>(a.x, b.x), 0.0);
  const double ih = std::max(std::min(ay1, by1) - std::max<double>(a.y, b.y), 0.0);
  const double inter = iw * ih;
  const double area_a = (ax1 - a.x) * (ay1 - a.y), area_b = (bx1 - b.x) * (by1 - b.y);
  const double uni = area_a + area_b - inter;
  if (area_a <= kEps || area_b <= kEps || uni <= kEps) return 0.0;
  return inter / uni;
}

/// One frame after relabelling: gt and tracker ids as 0-based indices, and
/// the IoU of every gt × tracker pair (row-major).
struct Frame {
  std::vector<int> gt, tr;
  std::vector<double> sim;
  double iou(size_t i, size_t j) const { return sim[i * tr.size() + j]; }
};

/// A sequence as the metrics read it (TrackEval's `data`).
struct Prepared {
  int num_gt_ids = 0, num_tr_ids = 0;
  long num_gt_dets = 0, num_tr_dets = 0;
  std::vector<Frame> frames;
};

/// Sorted distinct ids → 0-based indices.
std::unordered_map<int, int> relabel(const std::vector<MotBox>& boxes) {
  std::vector<int> ids;
  for (const auto& b : boxes) ids.push_back(b.id);
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  std::unordered_map<int, int> index;
  for (size_t i = 0; i < ids.size(); ++i) index[ids[i]] = static_cast<int>(i);
  return index;
}

/// Boxes of each frame (1-based frame f at index f - 1), ids relabelled.
/// Returns the number of distinct ids.
int bucket(const std::vector<MotBox>& boxes, int frames, const char* what,
            std::vector<std::vector<const MotBox*>>& per_frame, std::vector<std::vector<int>>& ids) {
  const auto index = relabel(boxes);
  per_frame.assign(frames, {});
  ids.assign(frames, {});
  for (const auto& b : boxes) {
    OD_CHECK(b.frame >= 1 && b.frame <= frames, "MOT sequence: ", what, " id ", b.id, " is on frame ", b.frame,
             ", outside 1..", frames);
    per_frame[b.frame - 1].push_back(&b);
    ids[b.frame - 1].push_back(index.at(b.id));
  }
  for (int f = 0; f < frames; ++f) {
    std::vector<int> sorted = ids[f];
    std::sort(sorted.begin(), sorted.end());
    const auto dup = std::adjacent_find(sorted.begin(), sorted.end());
    if (dup == sorted.end()) continue;
    const auto at = std::find(ids[f].begin(), ids[f].end(), *dup) - ids[f].begin();
    throw Error(detail::concat("MOT sequence: frame ", f + 1, " has ", what, " id ", per_frame[f][at]->id,
                               " more than once"));
  }
  return static_cast<int>(index.size());
}

Prepared prepare(const MotSequence& seq) {
  int frames = seq.frames;
  OD_CHECK(frames >= 0, "MOT sequence: frames = ", frames);
  if (frames == 0)
    for (const auto* v : {&seq.gt, &seq.tracks})
      for (const auto& b : *v) frames = std::max(frames, b.frame);
  std::vector<std::vector<const MotBox*>> gt_boxes, tr_boxes;
  Prepared p;
  std::vector<std::vector<int>> gt_ids, tr_ids;
  p.num_gt_ids = bucket(seq.gt, frames, "ground-truth", gt_boxes, gt_ids);
  p.num_tr_ids = bucket(seq.tracks, frames, "tracker", tr_boxes, tr_ids);
  p.num_gt_dets = static_cast<long>(seq.gt.size());
  p.num_tr_dets = static_cast<long>(seq.tracks.size());
  p.frames.resize(frames);
  for (int f = 0; f < frames; ++f) {
    Frame& fr = p.frames[f];
    fr.gt = std::move(gt_ids[f]);
    fr.tr = std::move(tr_ids[f]);
    fr.sim.resize(fr.gt.size() * fr.tr.size());
    for (size_t i = 0; i < fr.gt.size(); ++i)
      for (size_t j = 0; j < fr.tr.size(); ++j) fr.sim[i * fr.tr.size() + j] = box_iou(*gt_boxes[f][i], *tr_boxes[f][j]);
  }
  return p;
}

// ---- CLEAR ---------------------------------------------------------------

struct ClearCounts {
  long tp = 0, fp = 0, fn = 0, idsw = 0, mt = 0, pt = 0, ml = 0, frag = 0;
  double motp_sum = 0;
};

/// Per-gt-id state across frames. `last` is the tracker id of the gt's last
/// match however long ago (IDSW); `prev_step` is its match in the last frame
/// that had both gt and tracker boxes, -1 none (the pairing bonus, Frag).
struct ClearState {
  std::vector<int> last, prev_step;
  std::vector<long> frames_present, frames_matched, picked_up;
};

void clear_frame(const Frame& fr, double threshold, ClearState& s, ClearCounts& c) {
  const int ng = static_cast<int>(fr.gt.size()), nt = static_cast<int>(fr.tr.size());
  // Keeping last frame's pairs outweighs any IoU (+1000); pairs under the
  // threshold score 0 and are not made.
  std::vector<double> score(fr.sim.size());
  for (int i = 0; i < ng; ++i)
    for (int j = 0; j < nt; ++j) {
      const double iou = fr.iou(i, j);
      score[i * nt + j] = iou < threshold - kEps ? 0.0 : (fr.tr[j] == s.prev_step[fr.gt[i]] ? 1000.0 : 0.0) + iou;
    }
  const std::vector<int> match = max_score_assignment(score, ng, nt, kEps);
  for (int g : fr.gt) ++s.frames_present[g];
  std::vector<int> step(s.prev_step.size(), -1);
  long matched = 0;
  for (int i = 0; i < ng; ++i) {
    if (match[i] < 0) continue;
    const int g = fr.gt[i], t = fr.tr[match[i]];
    if (s.last[g] >= 0 && s.last[g] != t) ++c.idsw;
    s.last[g] = t;
    step[g] = t;
    ++s.frames_matched[g];
    if (s.prev_step[g] < 0) ++s.picked_up[g];
    c.motp_sum += fr.iou(i, match[i]);
    ++matched;
  }
  s.prev_step = std::move(step);
  c.tp += matched;
  c.fn += ng - matched;
  c.fp += nt - matched;
}

ClearCounts clear_counts(const Prepared& p, double threshold) {
  ClearCounts c;
  if (p.num_tr_dets == 0) {
    c.fn = p.num_gt_dets;
    c.ml = p.num_gt_ids;
    return c;
  }
  if (p.num_gt_dets == 0) {
    c.fp = p.num_tr_dets;
    return c;
  }
  const size_t n = p.num_gt_ids;
  ClearState s{std::vector<int>(n, -1), std::vector<int>(n, -1), std::vector<long>(n, 0), std::vector<long>(n, 0),
               std::vector<long>(n, 0)};
  for (const Frame& fr : p.frames) {
    if (fr.gt.empty()) {
      c.fp += static_cast<long>(fr.tr.size());
    } else if (fr.tr.empty()) {  // the previous pairs stay for the next frame's bonus
      c.fn += static_cast<long>(fr.gt.size());
      for (int g : fr.gt) ++s.frames_present[g];
    } else {
      clear_frame(fr, threshold, s, c);
    }
  }
  for (size_t g = 0; g < n; ++g) {
    if (s.frames_present[g] == 0) continue;
    const double ratio = double(s.frames_matched[g]) / double(s.frames_present[g]);
    c.mt += ratio > 0.8;
    c.pt += ratio >= 0.2 && !(ratio > 0.8);
    if (s.picked_up[g] > 0) c.frag += s.picked_up[g] - 1;
  }
  c.ml = static_cast<long>(n) - c.mt - c.pt;
  return c;
}

ClearMetrics clear_final(const ClearCounts& c) {
  ClearMetrics m;
  m.tp = c.tp;
  m.fp = c.fp;
  m.fn = c.fn;
  m.idsw = c.idsw;
  m.gt = c.tp + c.fn;
  m.mt = c.mt;
  m.pt = c.pt;
  m.ml = c.ml;
  m.frag = c.frag;
  m.mota = double(c.tp - c.fp - c.idsw) / std::max(1.0, double(m.gt));
  m.motp = c.motp_sum / std::max(1.0, double(c.tp));
  return m;
}

// ---- Identity ------------------------------------------------------------

IdentityMetrics identity_final(long idtp, long idfp, long idfn) {
  IdentityMetrics m;
  m.idtp = idtp;
  m.idfp = idfp;
  m.idfn = idfn;
  m.idr = idtp / std::max(1.0, double(idtp + idfn));
  m.idp = idtp / std::max(1.0, double(idtp + idfp));
  m.idf1 = idtp / std::max(1.0, idtp + 0.5 * idfp + 0.5 * idfn);
  return m;
}

/// TrackEval solves a (G+T)² assignment of IDFN + IDFP costs; its optimum is
/// the gt ↔ tracker bijection with the most frames of IoU ≥ threshold (IDTP),
/// and IDFN = gt boxes − IDTP, IDFP = tracker boxes − IDTP.
IdentityMetrics identity(const Prepared& p, double threshold) {
  if (p.num_tr_dets == 0) return identity_final(0, 0, p.num_gt_dets);
  if (p.num_gt_dets == 0) return identity_final(0, p.num_tr_dets, 0);
  const int G = p.num_gt_ids, T = p.num_tr_ids;
  std::vector<double> together(static_cast<size_t>(G) * T, 0.0);
  for (const Frame& fr : p.frames)
    for (size_t i = 0; i < fr.gt.size(); ++i)
      for (size_t j = 0; j < fr.tr.size(); ++j)
        if (fr.iou(i, j) >= threshold) together[static_cast<size_t>(fr.gt[i]) * T + fr.tr[j]] += 1;
  const std::vector<int> match = max_score_assignment(together, G, T, 0.0);
  long idtp = 0;
  for (int g = 0; g < G; ++g)
    if (match[g] >= 0) idtp += std::lround(together[static_cast<size_t>(g) * T + match[g]]);
  return identity_final(idtp, p.num_tr_dets - idtp, p.num_gt_dets - idtp);
}

// ---- HOTA ----------------------------------------------------------------

/// Per α: TP, FN, FP and the sequence's AssA and LocA (what combining sequences needs).
struct HotaCounts {
  AlphaArray tp{}, fn{}, fp{}, assa{}, loca{};
};

/// Global alignment of each gt id × tracker id (row-major): a Jaccard index
/// over the sequence of soft co-occurrences, each frame's IoU normalised by
/// the IoU both boxes have with everything else in that frame.
std::vector<double> global_alignment(const Prepared& p, std::vector<double>& gt_count, std::vector<double>& tr_count) {
  const int T = p.num_tr_ids;
  std::vector<double> together(static_cast<size_t>(p.num_gt_ids) * T, 0.0);
  gt_count.assign(p.num_gt_ids, 0.0);
  tr_count.assign(T, 0.0);
  for (const Frame& fr : p.frames) {
    const size_t ng = fr.gt.size(), nt = fr.tr.size();
    std::vector<double> row_sum(ng, 0.0), col_sum(nt, 0.0);
    for (size_t i = 0; i < ng; ++i)
      for (size_t j = 0; j < nt; ++j) {
        row_sum[i] += fr.iou(i, j);
        col_sum[j] += fr.iou(i, j);
      }
    for (size_t i = 0; i < ng; ++i)
      for (size_t j = 0; j < nt; ++j) {
        const double denom = col_sum[j] + row_sum[i] - fr.iou(i, j);
        if (denom > kEps) together[static_cast<size_t>(fr.gt[i]) * T + fr.tr[j]] += fr.iou(i, j) / denom;
      }
    for (int g : fr.gt) gt_count[g] += 1;
    for (int t : fr.tr) tr_count[t] += 1;
  }
  for (int g = 0; g < p.num_gt_ids; ++g)
    for (int t = 0; t < T; ++t) {
      double& a = together[static_cast<size_t>(g) * T + t];
      a = a / (gt_count[g] + tr_count[t] - a);
    }
  return together;
}

/// Matches of each gt id × tracker id per α, kept only for pairs that ever match.
using PairMatches = std::unordered_map<long, std::array<long, kAlphas>>;

void hota_frame(const Frame& fr, const std::vector<double>& alignment, int T, HotaCounts& h, AlphaArray& iou_sum,
                PairMatches& pairs) {
  const int ng = static_cast<int>(fr.gt.size()), nt = static_cast<int>(fr.tr.size());
  std::vector<double> score(fr.sim.size());
  for (int i = 0; i < ng; ++i)
    for (int j = 0; j < nt; ++j)
      score[i * nt + j] = alignment[static_cast<size_t>(fr.gt[i]) * T + fr.tr[j]] * fr.iou(i, j);
  const std::vector<int> match = max_score_assignment(score, ng, nt, -std::numeric_limits<double>::infinity());
  for (int a = 0; a < kAlphas; ++a) {
    long matched = 0;
    for (int i = 0; i < ng; ++i) {
      if (match[i] < 0 || fr.iou(i, match[i]) < alpha(a) - kEps) continue;
      ++matched;
      iou_sum[a] += fr.iou(i, match[i]);
      const long key = static_cast<long>(fr.gt[i]) * T + fr.tr[match[i]];
      ++pairs.try_emplace(key).first->second[a];  // a new pair starts at zero
    }
    h.tp[a] += matched;
    h.fn[a] += ng - matched;
    h.fp[a] += nt - matched;
  }
}

HotaCounts hota_counts(const Prepared& p) {
  HotaCounts h;
  if (p.num_tr_dets == 0 || p.num_gt_dets == 0) {
    h.fn.fill(double(p.num_tr_dets == 0 ? p.num_gt_dets : 0));
    h.fp.fill(double(p.num_tr_dets == 0 ? 0 : p.num_tr_dets));
    h.loca.fill(1.0);
    return h;
  }
  std::vector<double> gt_count, tr_count;
  const std::vector<double> alignment = global_alignment(p, gt_count, tr_count);
  const int T = p.num_tr_ids;
  AlphaArray iou_sum{};
  PairMatches pairs;
  for (const Frame& fr : p.frames) {
    if (fr.gt.empty() || fr.tr.empty()) {
      for (int a = 0; a < kAlphas; ++a) {
        h.fp[a] += double(fr.tr.size());
        h.fn[a] += double(fr.gt.size());
      }
      continue;
    }
    hota_frame(fr, alignment, T, h, iou_sum, pairs);
  }
  // AssA: each TP weighted by its pair's TPA / (TPA + FNA + FPA), where
  // TPA + FNA + FPA = |gt track| + |tracker track| − TPA.
  AlphaArray weighted{};
  for (const auto& [key, counts] : pairs) {
    const double both = gt_count[key / T] + tr_count[key % T];
    for (int a = 0; a < kAlphas; ++a) weighted[a] += counts[a] * (counts[a] / std::max(1.0, both - counts[a]));
  }
  for (int a = 0; a < kAlphas; ++a) {
    h.assa[a] = weighted[a] / std::max(1.0, h.tp[a]);
    h.loca[a] = std::max(1e-10, iou_sum[a]) / std::max(1e-10, h.tp[a]);
  }
  return h;
}

HotaMetrics hota_final(const HotaCounts& h) {
  HotaMetrics m;
  std::vector<double> loca_alpha(h.loca.begin(), h.loca.end());
  for (int a = 0; a < kAlphas; ++a) {
    const double det_a = h.tp[a] / std::max(1.0, h.tp[a] + h.fn[a] + h.fp[a]);
    m.alphas.push_back(alpha(a));
    m.deta_alpha.push_back(det_a);
    m.assa_alpha.push_back(h.assa[a]);
    m.hota_alpha.push_back(std::sqrt(det_a * h.assa[a]));
  }
  auto mean = [](const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0) / v.size(); };
  m.hota = mean(m.hota_alpha);
  m.deta = mean(m.deta_alpha);
  m.assa = mean(m.assa_alpha);
  m.loca = mean(loca_alpha);
  return m;
}

/// Everything a sequence contributes to the combined figures.
struct SequenceCounts {
  ClearCounts clear;
  long idtp = 0, idfp = 0, idfn = 0;
  HotaCounts hota;
};

SequenceCounts sequence_counts(const MotSequence& seq, double threshold) {
  const Prepared p = prepare(seq);
  SequenceCounts s;
  s.clear = clear_counts(p, threshold);
  const IdentityMetrics id = identity(p, threshold);
  s.idtp = id.idtp;
  s.idfp = id.idfp;
  s.idfn = id.idfn;
  s.hota = hota_counts(p);
  return s;
}

}  // namespace

MotMetrics evaluate_mot(const MotSequence& seq, double threshold) {
  const SequenceCounts s = sequence_counts(seq, threshold);
  return {clear_final(s.clear), identity_final(s.idtp, s.idfp, s.idfn), hota_final(s.hota)};
}

MotMetrics evaluate_mot(const std::vector<MotSequence>& seqs, double threshold) {
  if (seqs.size() == 1) return evaluate_mot(seqs[0], threshold);
  SequenceCounts sum;
  AlphaArray assa_weighted{}, loca_weighted{};
  for (const MotSequence& seq : seqs) {
    const SequenceCounts s = sequence_counts(seq, threshold);
    ClearCounts& c = sum.clear;
    c.tp += s.clear.tp;
    c.fp += s.clear.fp;
    c.fn += s.clear.fn;
    c.idsw += s.clear.idsw;
    c.mt += s.clear.mt;
    c.pt += s.clear.pt;
    c.ml += s.clear.ml;
    c.frag += s.clear.frag;
    c.motp_sum += s.clear.motp_sum;
    sum.idtp += s.idtp;
    sum.idfp += s.idfp;
    sum.idfn += s.idfn;
    for (int a = 0; a < kAlphas; ++a) {
      sum.hota.tp[a] += s.hota.tp[a];
      sum.hota.fn[a] += s.hota.fn[a];
      sum.hota.fp[a] += s.hota.fp[a];
      assa_weighted[a] += s.hota.assa[a] * s.hota.tp[a];
      loca_weighted[a] += s.hota.loca[a] * s.hota.tp[a];
    }
  }
  for (int a = 0; a < kAlphas; ++a) {
    sum.hota.assa[a] = assa_weighted[a] / std::max(1.0, sum.hota.tp[a]);
    sum.hota.loca[a] = std::max(1e-10, loca_weighted[a]) / std::max(1e-10, sum.hota.tp[a]);
  }
  return {clear_final(sum.clear), identity_final(sum.idtp, sum.idfp, sum.idfn), hota_final(sum.hota)};
}

}  // namespace omnidist::track
