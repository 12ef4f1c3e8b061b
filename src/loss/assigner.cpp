#include "omnidist/loss/assigner.hpp"

#include "omnidist/model/anchor_layout.hpp"
#include "omnidist/model/box_ops.hpp"

namespace omnidist::loss {

using torch::indexing::Slice;

namespace {

// Candidates of one level before the clamp: also returns the rows of
// `targets` they came from, which OTA needs.
struct Candidates {
  LevelAssignment la;
  torch::Tensor target_row;  // long [n]
};

Candidates three_positive_level(const torch::Tensor& level, const torch::Tensor& targets,
                                const torch::Tensor& anchors, double anchor_t) {
  const int64_t na = level.size(1), ny = level.size(2), nx = level.size(3);
  const int64_t nt = targets.size(0);
  auto fopt = targets.options();
  auto lopt = fopt.dtype(torch::kLong);
  Candidates c;
  if (nt == 0) {
    auto e = torch::zeros({0}, lopt);
    c.la = {e, e, e, e, torch::zeros({0, 4}, fopt), torch::zeros({0, 2}, fopt), e, torch::zeros({0}, fopt)};
    c.target_row = e;
    return c;
  }
  // [na, nt]: every target against every anchor of this level.
  auto rows = torch::arange(nt, lopt).view({1, nt}).expand({na, nt});
  auto ai = torch::arange(na, lopt).view({na, 1}).expand({na, nt});
  auto gain = torch::tensor({(double)nx, (double)ny, (double)nx, (double)ny}, fopt);
  auto txywh = targets.index({Slice(), Slice(2, 6)}) * gain;  // [nt,4] grid units
  auto wh = txywh.index({Slice(), Slice(2, 4)});
  auto r = wh.unsqueeze(0) / anchors.view({na, 1, 2});      // [na, nt, 2]
  auto keep = torch::max(r, 1.0 / r).amax(2) < anchor_t;     // [na, nt]
  auto t_rows = rows.index({keep});
  auto t_anchor = ai.index({keep});
  auto t = txywh.index({t_rows});                             // [m,4]
  // Neighbour cells: offsets (0,0), (1,0), (0,1), (-1,0), (0,-1) scaled by 0.5.
  const double g = 0.5;
  auto gxy = t.index({Slice(), Slice(0, 2)});
  auto gxi = torch::tensor({(double)nx, (double)ny}, fopt) - gxy;
  auto frac = torch::fmod(gxy, 1.0), fraci = torch::fmod(gxi, 1.0);
  auto jk = (frac < g) & (gxy > 1.0);
  auto lm = (fraci < g) & (gxi > 1.0);
  auto sel = torch::stack({torch::ones_like(jk.select(1, 0)), jk.select(1, 0), jk.select(1, 1),
                           lm.select(1, 0), lm.select(1, 1)});  // [5, m]
  auto off = torch::tensor({0.0, 0.0, 1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, -1.0}, fopt).view({5, 1, 2}) * g;
  const int64_t m = t.size(0);
  auto rep = [&](const torch::Tensor& x) {
    std::vector<int64_t> shape{5};
    for (auto s : x.sizes()) shape.push_back(s);
    return x.unsqueeze(0).expand(shape).index({sel});
  };
  auto t5 = rep(t);
  auto rows5 = rep(t_rows);
  auto anc5 = rep(t_anchor);
  auto offsets = off.expand({5, m, 2}).index({sel});
  auto gxy5 = t5.index({Slice(), Slice(0, 2)});
  auto gwh5 = t5.index({Slice(), Slice(2, 4)});
  auto gij = (gxy5 - offsets).to(torch::kLong);
  auto gi = gij.select(1, 0).clamp(0, nx - 1);
  auto gj = gij.select(1, 1).clamp(0, ny - 1);
  auto gij_c = torch::stack({gi, gj}, 1).to(fopt.dtype());
  c.la.b = targets.index({rows5, 0}).to(torch::kLong);
  c.la.a = anc5;
  c.la.gj = gj;
  c.la.gi = gi;
  c.la.tbox = torch::cat({gxy5 - gij_c, gwh5}, 1);
  c.la.anchors = anchors.index({anc5});
  c.la.tcls = targets.index({rows5, 1}).to(torch::kLong);
  c.la.tdist = targets.index({rows5, 6});
  c.target_row = rows5;
  return c;
}

}  // namespace

std::vector<LevelAssignment> assign_3_positive(const std::vector<torch::Tensor>& levels,
                                               const torch::Tensor& targets,
                                               const torch::Tensor& anchors_grid,
                                               const AssignOptions& opt) {
  std::vector<LevelAssignment> out;
  auto t = targets.to(levels[0].device()).to(torch::kFloat);
  for (size_t i = 0; i < levels.size(); ++i)
    out.push_back(three_positive_level(levels[i], t, anchors_grid[i].to(t.options()), opt.anchor_t).la);
  return out;
}

namespace {

// One image's 3-positive candidates over all levels, concatenated.
struct ImageCandidates {
  torch::Tensor pxyxy;      // [n,4] predicted boxes, pixels
  torch::Tensor obj, cls;   // [n,1], [n,nc] raw logits
  torch::Tensor layer;      // long [n]: level of each candidate
  torch::Tensor local_idx;  // long [n]: its index within that level's candidates
};

// Decodes the predictions at image `bi`'s candidates; false when it has none.
bool gather_image_candidates(const std::vector<torch::Tensor>& levels, const std::vector<Candidates>& cand,
                             int64_t bi, const std::vector<int64_t>& strides, int nc,
                             const torch::TensorOptions& lopt, ImageCandidates& out) {
  std::vector<torch::Tensor> pxyxy, pobj, pcls, layer, local_idx, cand_row;
  for (size_t i = 0; i < levels.size(); ++i) {
    auto& la = cand[i].la;
    auto idx = torch::nonzero(la.b == bi).view(-1);
    if (idx.numel() == 0) continue;
    auto b = la.b.index({idx}), a = la.a.index({idx}), gj = la.gj.index({idx}), gi = la.gi.index({idx});
    auto fg = levels[i].index({b, a, gj, gi}).to(torch::kFloat);
    auto grid = torch::stack({gi, gj}, 1).to(torch::kFloat);
    auto pxy = (fg.index({Slice(), Slice(0, 2)}).sigmoid() * 2 - 0.5 + grid) * (double)strides[i];
    auto pwh = (fg.index({Slice(), Slice(2, 4)}).sigmoid() * 2).pow(2) * la.anchors.index({idx}) *
               (double)strides[i];
    pxyxy.push_back(model::xywh2xyxy(torch::cat({pxy, pwh}, 1)));
    pobj.push_back(fg.index({Slice(), Slice(model::AnchorLayout::kObj, model::AnchorLayout::kObj + 1)}));
    pcls.push_back(fg.index({Slice(), Slice(model::AnchorLayout::kCls, model::AnchorLayout::kCls + nc)}));
    layer.push_back(torch::full({idx.size(0)}, (int64_t)i, lopt));
    local_idx.push_back(idx);
    cand_row.push_back(cand[i].target_row.index({idx}));
  }
  if (pxyxy.empty()) return false;
  out.pxyxy = torch::cat(pxyxy), out.obj = torch::cat(pobj), out.cls = torch::cat(pcls);
  out.layer = torch::cat(layer), out.local_idx = torch::cat(local_idx);
  return true;
}

// OTA cost [num_gt, n] of assigning each ground truth to each candidate
// (class BCE + 3 * IoU loss); `dyn_k` gets each ground truth's dynamic k,
// the sum of its 10 best IoUs.
torch::Tensor ota_cost(const torch::Tensor& txyxy, const torch::Tensor& this_t, const ImageCandidates& c, int nc,
                       torch::Tensor& dyn_k) {
  const int64_t num_gt = txyxy.size(0), nc_cand = c.pxyxy.size(0);
  auto iou = model::box_iou(txyxy, c.pxyxy);  // [num_gt, nc_cand]
  auto iou_loss = -torch::log(iou + 1e-8);
  auto topk = std::get<0>(iou.topk(std::min<int64_t>(10, nc_cand), 1));
  dyn_k = topk.sum(1).to(torch::kInt).clamp_min(1);
  auto onehot = torch::one_hot(this_t.select(1, 1).to(torch::kLong), nc).to(torch::kFloat);
  auto prob = (c.cls.sigmoid().unsqueeze(0) * c.obj.sigmoid().unsqueeze(0)).sqrt().expand({num_gt, nc_cand, nc});
  auto logit = torch::log(prob / (1 - prob));
  auto cls_cost = torch::binary_cross_entropy_with_logits(
                      logit, onehot.unsqueeze(1).expand({num_gt, nc_cand, nc}), {}, {}, at::Reduction::None)
                      .sum(-1);
  return cls_cost + 3.0 * iou_loss;
}

// 0/1 matching [num_gt, n]: each ground truth takes its dyn_k cheapest
// candidates; a candidate taken by several keeps only the cheapest one.
torch::Tensor dynamic_k_match(const torch::Tensor& cost, const torch::Tensor& dyn_k) {
  const int64_t num_gt = cost.size(0), nc_cand = cost.size(1);
  auto match = torch::zeros_like(cost);
  auto dk = dyn_k.cpu();
  for (int64_t g = 0; g < num_gt; ++g) {
    int64_t k = std::min<int64_t>(dk[g].item<int>(), nc_cand);
    auto pos = std::get<1>(cost[g].topk(k, 0, /*largest=*/false));
    match[g].index_fill_(0, pos, 1.0);
  }
  auto per_anchor = match.sum(0);
  auto multi = per_anchor > 1;
  if (multi.any().item<bool>()) {
    auto cols = torch::nonzero(multi).view(-1);
    auto argmin = std::get<1>(cost.index({Slice(), cols}).min(0));
    match.index_put_({Slice(), cols}, 0.0);
    match.index_put_({argmin, cols}, 1.0);
  }
  return match;
}

// Appends, per level, the matched candidates' indices and the `targets` rows
// (`trows` maps this image's ground truths to them) they were matched to.
void keep_matches(const torch::Tensor& match, const ImageCandidates& c, const torch::Tensor& trows,
                  std::vector<std::vector<torch::Tensor>>& keep_idx, std::vector<std::vector<torch::Tensor>>& keep_row) {
  auto fg_mask = match.sum(0) > 0;
  auto fg_cols = torch::nonzero(fg_mask).view(-1);
  auto matched_gt = match.index({Slice(), fg_cols}).argmax(0);  // row within this_t
  auto Lf = c.layer.index({fg_cols}), LIf = c.local_idx.index({fg_cols});
  auto rows_global = trows.index({matched_gt});
  for (size_t i = 0; i < keep_idx.size(); ++i) {
    auto sel = torch::nonzero(Lf == (int64_t)i).view(-1);
    if (sel.numel() == 0) continue;
    keep_idx[i].push_back(LIf.index({sel}));
    keep_row[i].push_back(rows_global.index({sel}));
  }
}

// Level assignment of the kept candidates `idx`, with the targets of their
// matched `targets` rows `rows`.
LevelAssignment matched_level(const LevelAssignment& la, const torch::Tensor& level, const torch::Tensor& targets,
                              const torch::Tensor& idx, const torch::Tensor& rows) {
  const int64_t ny = level.size(2), nx = level.size(3);
  LevelAssignment o;
  o.b = la.b.index({idx});
  o.a = la.a.index({idx});
  o.gj = la.gj.index({idx});
  o.gi = la.gi.index({idx});
  o.anchors = la.anchors.index({idx});
  // The matched target may differ from the candidate's original one.
  auto t = targets.index({rows});
  auto gain = torch::tensor({(double)nx, (double)ny, (double)nx, (double)ny}, targets.options());
  auto txywh = t.index({Slice(), Slice(2, 6)}) * gain;
  auto grid = torch::stack({o.gi, o.gj}, 1).to(torch::kFloat);
  o.tbox = torch::cat({txywh.index({Slice(), Slice(0, 2)}) - grid, txywh.index({Slice(), Slice(2, 4)})}, 1);
  o.tcls = t.select(1, 1).to(torch::kLong);
  o.tdist = t.select(1, 6);
  return o;
}

}  // namespace

std::vector<LevelAssignment> assign_ota(const std::vector<torch::Tensor>& levels,
                                        const torch::Tensor& targets_in,
                                        const torch::Tensor& anchors_grid,
                                        const std::vector<int64_t>& strides,
                                        const AssignOptions& opt) {
  torch::NoGradGuard no_grad;
  const size_t nl = levels.size();
  auto targets = targets_in.to(levels[0].device()).to(torch::kFloat);
  const int64_t bs = levels[0].size(0);
  const double img_h = levels[0].size(2) * strides[0], img_w = levels[0].size(3) * strides[0];
  std::vector<Candidates> cand;
  for (size_t i = 0; i < nl; ++i)
    cand.push_back(three_positive_level(levels[i], targets, anchors_grid[i].to(targets.options()), opt.anchor_t));

  // Gather the per-level selections, as lists of index tensors per level.
  std::vector<std::vector<torch::Tensor>> keep_idx(nl);
  std::vector<std::vector<torch::Tensor>> keep_row(nl);
  auto lopt = targets.options().dtype(torch::kLong);
  for (int64_t bi = 0; bi < bs; ++bi) {
    auto tmask = targets.select(1, 0) == bi;
    auto trows = torch::nonzero(tmask).view(-1);
    const int64_t num_gt = trows.size(0);
    if (num_gt == 0) continue;
    auto this_t = targets.index({trows});
    auto scale = torch::tensor({img_w, img_h, img_w, img_h}, targets.options());
    auto txyxy = model::xywh2xyxy(this_t.index({Slice(), Slice(2, 6)}) * scale);
    ImageCandidates c;
    if (!gather_image_candidates(levels, cand, bi, strides, opt.nc, lopt, c)) continue;
    torch::Tensor dyn_k;
    auto cost = ota_cost(txyxy, this_t, c, opt.nc, dyn_k);
    auto match = dynamic_k_match(cost, dyn_k);
    keep_matches(match, c, trows, keep_idx, keep_row);
  }

  std::vector<LevelAssignment> out(nl);
  for (size_t i = 0; i < nl; ++i) {
    torch::Tensor idx = keep_idx[i].empty() ? torch::zeros({0}, lopt) : torch::cat(keep_idx[i]);
    torch::Tensor rows = keep_row[i].empty() ? torch::zeros({0}, lopt) : torch::cat(keep_row[i]);
    out[i] = matched_level(cand[i].la, levels[i], targets, idx, rows);
  }
  return out;
}

}  // namespace omnidist::loss
