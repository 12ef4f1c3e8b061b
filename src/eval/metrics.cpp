#include "omnidist/eval/metrics.hpp"

#include <algorithm>

#include "omnidist/core/error.hpp"

namespace omnidist::eval {

// ---- DetectionEvaluator ----------------------------------------------------

void DetectionEvaluator::reset() {
  n_images_ = 0;
  tp_.clear();
  conf_.clear();
  pred_cls_.clear();
  target_cls_.clear();
  images_of_class_.clear();
}

void DetectionEvaluator::process(const ImageRecord& rec, const ImageMatch& m) {
  ++n_images_;
  for (size_t i = 0; i < rec.detections.size(); ++i) {
    tp_.push_back(m.tp.at(i));
    conf_.push_back(rec.detections[i].score);
    pred_cls_.push_back(rec.detections[i].cls);
  }
  std::vector<int> seen;
  for (const auto& g : rec.truths) {
    target_cls_.push_back(g.cls);
    if (g.cls >= 0 && std::find(seen.begin(), seen.end(), g.cls) == seen.end()) seen.push_back(g.cls);
  }
  for (int c : seen) {
    if (static_cast<std::size_t>(c) >= images_of_class_.size()) images_of_class_.resize(c + 1, 0);
    ++images_of_class_[c];
  }
}

void DetectionEvaluator::evaluate(Metrics& out, const std::vector<std::string>& names) const {
  out.n_images = n_images_;
  out.n_gt = static_cast<long>(target_cls_.size());
  out.n_pred = static_cast<long>(conf_.size());
  out.ap = ap_per_class(tp_, conf_, pred_cls_, target_cls_);
  out.precision = out.ap.mp;
  out.recall = out.ap.mr;
  out.map50 = out.ap.map50;
  out.map50_95 = out.ap.map50_95;
  out.best_conf = out.ap.best_conf;
  const int nc = std::max<int>(nc_, static_cast<int>(names.size()));
  out.per_class.assign(nc, ClassMetrics{});
  for (int c = 0; c < nc; ++c) {
    out.per_class[c].cls = c;
    out.per_class[c].name = c < static_cast<int>(names.size()) ? names[c] : std::to_string(c);
  }
  for (int c : pred_cls_) ++out.per_class.at(c).n_pred;
  for (std::size_t c = 0; c < images_of_class_.size() && c < out.per_class.size(); ++c)
    out.per_class[c].n_images = images_of_class_[c];
  for (const auto& ca : out.ap.classes) {
    auto& pc = out.per_class.at(ca.cls);
    pc.n_gt = ca.n_gt;
    pc.scored = true;
    pc.precision = ca.precision;
    pc.recall = ca.recall;
    pc.map50 = ca.ap.empty() ? 0 : ca.ap[0];
    double s = 0;
    for (double a : ca.ap) s += a;
    pc.map50_95 = ca.ap.empty() ? 0 : s / ca.ap.size();
  }
}

// ---- DistanceEvaluator -----------------------------------------------------

void DistanceEvaluator::reset() {
  pairs_.clear();
  gt_distances_.clear();
  gt_classes_.clear();
}

void DistanceEvaluator::process(const ImageRecord& rec, const ImageMatch& m) {
  for (size_t i = 0; i < rec.detections.size(); ++i) {
    if (m.gt[i] < 0) continue;
    const auto& d = rec.detections[i];
    const auto& g = rec.truths.at(m.gt[i]);
    MatchedPair p;
    p.image = rec.image;
    p.group = rec.group;
    p.cls = d.cls;
    p.score = d.score;
    p.iou = m.iou[i];
    p.d = g.has_distance() ? g.distance : -1.0;
    p.d_hat = d.distance >= 0 ? d.distance : -1.0;
    p.scale = d.distance_scale > 0 ? d.distance_scale : -1.0;
    pairs_.push_back(p);
  }
  for (const auto& g : rec.truths)
    if (g.has_distance()) {
      gt_distances_.push_back(g.distance);
      gt_classes_.push_back(g.cls);
    }
}

void DistanceEvaluator::evaluate(Metrics& out) const {
  out.distance = distance_errors(pairs_);
  out.n_gt_distance = static_cast<long>(gt_distances_.size());
  out.distance.n_gt = out.n_gt_distance;
  for (auto& pc : out.per_class) {
    std::vector<MatchedPair> sel;
    for (const auto& p : pairs_)
      if (p.cls == pc.cls) sel.push_back(p);
    pc.distance = distance_errors(sel);
    for (int c : gt_classes_) pc.distance.n_gt += (c == pc.cls);
  }
  out.per_bin.clear();
  if (bins_.size() < 2) return;
  const int nb = static_cast<int>(bins_.size()) - 1;
  std::vector<std::vector<MatchedPair>> sel(nb);
  for (const auto& p : pairs_)
    if (int b = distance_bin(p.d, bins_); b >= 0) sel[b].push_back(p);
  for (int b = 0; b < nb; ++b) {
    BinMetrics bm;
    bm.lo = bins_[b];
    bm.hi = bins_[b + 1];
    bm.label = bin_label(bins_, b);
    bm.distance = distance_errors(sel[b]);
    for (float d : gt_distances_) bm.distance.n_gt += (distance_bin(d, bins_) == b);
    out.per_bin.push_back(bm);
  }
}

// ---- MetricsEvaluator ------------------------------------------------------

MetricsEvaluator::MetricsEvaluator(MetricsOptions opt)
    : opt_(std::move(opt)), all_(make_stream()), confusion_(static_cast<int>(opt_.names.size())) {
  OD_CHECK(!opt_.iou_thresholds.empty(), "MetricsEvaluator: no IoU thresholds");
}

MetricsEvaluator::Stream MetricsEvaluator::make_stream() const {
  return Stream{DetectionEvaluator(static_cast<int>(opt_.names.size())), DistanceEvaluator(opt_.distance_bins)};
}

void MetricsEvaluator::reset() {
  all_.det.reset();
  all_.dist.reset();
  confusion_ = ConfusionMatrix(static_cast<int>(opt_.names.size()));
  groups_.clear();
}

void MetricsEvaluator::process(const ImageRecord& rec) {
  const int nc = static_cast<int>(opt_.names.size());
  for (const auto& d : rec.detections)
    OD_CHECK(d.cls >= 0 && (nc == 0 || d.cls < nc), "image ", rec.image, ": detection class ", d.cls,
             " out of range [0, ", nc, ")");
  for (const auto& g : rec.truths)
    OD_CHECK(g.cls >= 0 && (nc == 0 || g.cls < nc), "image ", rec.image, ": ground-truth class ", g.cls,
             " out of range [0, ", nc, ")");
  const auto& thr = opt_.iou_thresholds;
  const ImageMatch m_ap = match_image(rec.detections, rec.truths, thr, thr.front());
  const ImageMatch m_dist =
      opt_.match_iou == thr.front() ? m_ap : match_image(rec.detections, rec.truths, thr, opt_.match_iou);
  auto feed = [&](Stream& s) {
    s.det.process(rec, m_ap);
    s.dist.process(rec, m_dist);
  };
  feed(all_);
  confusion_.process(rec);
  if (opt_.grouped) {
    const std::string key = rec.group.empty() ? "unknown" : rec.group;
    auto it = groups_.find(key);
    if (it == groups_.end()) it = groups_.emplace(key, make_stream()).first;
    feed(it->second);
  }
}

MetricsReport MetricsEvaluator::evaluate() const {
  MetricsReport r;
  r.options = opt_;
  auto score = [&](const Stream& s, Metrics& out) {
    s.det.evaluate(out, opt_.names);
    s.dist.evaluate(out);
  };
  score(all_, r.overall);
  for (const auto& [k, s] : groups_) score(s, r.groups[k]);
  r.pairs = all_.dist.pairs();
  r.confusion = confusion_.counts();
  return r;
}

}  // namespace omnidist::eval
