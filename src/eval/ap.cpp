#include "omnidist/eval/ap.hpp"

#include <algorithm>
#include <map>
#include <numeric>

#include "omnidist/core/error.hpp"

namespace omnidist::eval {

double np_interp(double x, const std::vector<double>& xp, const std::vector<double>& fp, double left,
                 double right) {
  OD_CHECK(!xp.empty() && xp.size() == fp.size(), "np_interp: xp and fp must be non-empty and of equal length");
  const size_t n = xp.size();
  if (x < xp.front()) return left;
  if (x > xp.back()) return right;
  // Last index j with xp[j] <= x (numpy's binary_search_with_guess).
  const size_t j = static_cast<size_t>(std::upper_bound(xp.begin(), xp.end(), x) - xp.begin()) - 1;
  if (j == n - 1 || xp[j] == x) return fp[j];
  const double slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j]);
  return slope * (x - xp[j]) + fp[j];
}

double trapz(const std::vector<double>& y, const std::vector<double>& x) {
  double s = 0;
  for (size_t i = 1; i < x.size() && i < y.size(); ++i) s += (x[i] - x[i - 1]) * (y[i] + y[i - 1]) / 2.0;
  return s;
}

std::vector<double> linspace(double a, double b, int n) {
  std::vector<double> v(std::max(n, 0));
  if (n == 1) v[0] = a;
  // numpy: a + i*step, the last point set to b exactly.
  for (int i = 0; i < n && n > 1; ++i) v[i] = a + i * ((b - a) / (n - 1));
  if (n > 1) v[n - 1] = b;
  return v;
}

double compute_ap(const std::vector<double>& recall, const std::vector<double>& precision, std::vector<double>* mrec_out,
                  std::vector<double>* mpre_out) {
  OD_CHECK(!recall.empty() && recall.size() == precision.size(), "compute_ap: empty or mismatched curves");
  std::vector<double> mrec, mpre;
  mrec.reserve(recall.size() + 2);
  mpre.reserve(recall.size() + 2);
  mrec.push_back(0.0);
  mrec.insert(mrec.end(), recall.begin(), recall.end());
  mrec.push_back(recall.back() + 0.01);
  mpre.push_back(1.0);
  mpre.insert(mpre.end(), precision.begin(), precision.end());
  mpre.push_back(0.0);
  for (size_t i = mpre.size() - 1; i-- > 0;) mpre[i] = std::max(mpre[i], mpre[i + 1]);
  const auto x = linspace(0, 1, 101);
  std::vector<double> y(x.size());
  for (size_t i = 0; i < x.size(); ++i) y[i] = np_interp(x[i], mrec, mpre, mpre.front(), mpre.back());
  const double ap = trapz(y, x);
  if (mrec_out) *mrec_out = std::move(mrec);
  if (mpre_out) *mpre_out = std::move(mpre);
  return ap;
}

namespace {

// Descending-confidence cumulative recall and precision of one class's
// detections `idx`, one curve per IoU threshold: [nt][m].
void cumulative_pr(const std::vector<std::vector<bool>>& tp, const std::vector<size_t>& idx, size_t nt, long n_l,
                   std::vector<std::vector<double>>& recall, std::vector<std::vector<double>>& precision) {
  const size_t m = idx.size();
  recall.assign(nt, std::vector<double>(m));
  precision.assign(nt, std::vector<double>(m));
  for (size_t t = 0; t < nt; ++t) {
    double tpc = 0, fpc = 0;
    for (size_t i = 0; i < m; ++i) {
      const bool hit = tp[idx[i]][t];
      tpc += hit;
      fpc += !hit;
      recall[t][i] = tpc / (n_l + 1e-16);
      precision[t][i] = tpc / (tpc + fpc);
    }
  }
}

// AP per threshold and the P, R, F1 and PR curves on the grid `px` of class
// `c` with `n_l` ground truths; `order` sorts all detections by confidence.
ClassAP score_class(int c, long n_l, const std::vector<size_t>& order, const std::vector<std::vector<bool>>& tp,
                    const std::vector<double>& conf, const std::vector<int>& pred_cls, size_t nt,
                    const std::vector<double>& px) {
  ClassAP ca;
  ca.cls = c;
  ca.n_gt = n_l;
  ca.ap.assign(nt, 0.0);
  ca.p_curve.assign(px.size(), 0.0);
  ca.r_curve.assign(px.size(), 0.0);
  ca.pr_curve.assign(px.size(), 0.0);
  std::vector<size_t> idx;
  for (size_t k : order)
    if (pred_cls[k] == c) idx.push_back(k);
  ca.n_pred = static_cast<long>(idx.size());
  if (!idx.empty()) {
    const size_t m = idx.size();
    std::vector<double> neg_conf(m);
    for (size_t i = 0; i < m; ++i) neg_conf[i] = -conf[idx[i]];
    std::vector<std::vector<double>> recall, precision;
    cumulative_pr(tp, idx, nt, n_l, recall, precision);
    for (size_t g = 0; g < px.size(); ++g) {
      ca.r_curve[g] = np_interp(-px[g], neg_conf, recall[0], 0.0, recall[0].back());
      ca.p_curve[g] = np_interp(-px[g], neg_conf, precision[0], 1.0, precision[0].back());
    }
    for (size_t t = 0; t < nt; ++t) {
      std::vector<double> mrec, mpre;
      ca.ap[t] = compute_ap(recall[t], precision[t], &mrec, &mpre);
      if (t == 0)
        for (size_t g = 0; g < px.size(); ++g) ca.pr_curve[g] = np_interp(px[g], mrec, mpre, mpre.front(), mpre.back());
    }
  }
  ca.f1_curve.resize(px.size());
  for (size_t g = 0; g < px.size(); ++g)
    ca.f1_curve[g] = 2 * ca.p_curve[g] * ca.r_curve[g] / (ca.p_curve[g] + ca.r_curve[g] + 1e-16);
  return ca;
}

// Confidence of maximal mean F1 (first maximum, as numpy's argmax).
void pick_best_confidence(APResult& res) {
  const auto& px = res.grid;
  double best = -1;
  for (size_t g = 0; g < px.size(); ++g) {
    double mean = 0;
    for (auto& ca : res.classes) mean += ca.f1_curve[g];
    mean /= res.classes.size();
    if (mean > best) {
      best = mean;
      res.best_index = static_cast<int>(g);
    }
  }
  res.best_conf = px[res.best_index];
}

// Per-class P, R, F1 at the best confidence and the class means.
void summarise_at_best(APResult& res, size_t nt, bool any_tp) {
  const double ncls = static_cast<double>(res.classes.size());
  for (auto& ca : res.classes) {
    ca.precision = ca.p_curve[res.best_index];
    ca.recall = ca.r_curve[res.best_index];
    ca.f1 = ca.f1_curve[res.best_index];
    if (!any_tp) continue;
    res.mp += ca.precision / ncls;
    res.mr += ca.recall / ncls;
    res.map50 += ca.ap[0] / ncls;
    res.map50_95 += std::accumulate(ca.ap.begin(), ca.ap.end(), 0.0) / nt / ncls;
  }
  if (!any_tp)  // test.py reports zeros when nothing is a true positive
    for (auto& ca : res.classes) {
      ca.precision = ca.recall = ca.f1 = 0;
      std::fill(ca.ap.begin(), ca.ap.end(), 0.0);
    }
}

}  // namespace

APResult ap_per_class(const std::vector<std::vector<bool>>& tp, const std::vector<double>& conf,
                      const std::vector<int>& pred_cls, const std::vector<int>& target_cls) {
  OD_CHECK(tp.size() == conf.size() && conf.size() == pred_cls.size(),
           "ap_per_class: tp, conf and pred_cls differ in length");
  const size_t nt = tp.empty() ? 1 : tp.front().size();
  for (auto& row : tp) OD_CHECK(row.size() == nt, "ap_per_class: ragged tp rows");

  APResult res;
  res.grid = linspace(0, 1, 1000);

  std::vector<size_t> order(conf.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return conf[a] > conf[b]; });

  std::map<int, long> n_gt;
  for (int c : target_cls) ++n_gt[c];
  bool any_tp = false;
  for (auto& row : tp)
    for (bool b : row) any_tp = any_tp || b;

  for (auto [c, n_l] : n_gt) res.classes.push_back(score_class(c, n_l, order, tp, conf, pred_cls, nt, res.grid));
  if (res.classes.empty()) return res;

  pick_best_confidence(res);
  summarise_at_best(res, nt, any_tp);
  return res;
}

}  // namespace omnidist::eval
