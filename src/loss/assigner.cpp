#include "omnidist/loss/assigner.hpp"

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
    std::vector<torch::Tensor> pxyxy, pobj, pcls, layer, local_idx, cand_row;
    for (size_t i = 0; i < nl; ++i) {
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
      pobj.push_back(fg.index({Slice(), Slice(4, 5)}));
      pcls.push_back(fg.index({Slice(), Slice(5, 5 + opt.nc)}));
      layer.push_back(torch::full({idx.size(0)}, (int64_t)i, lopt));
      local_idx.push_back(idx);
      cand_row.push_back(cand[i].target_row.index({idx}));
    }
    if (pxyxy.empty()) continue;
    auto P = torch::cat(pxyxy), O = torch::cat(pobj), C = torch::cat(pcls);
    auto L = torch::cat(layer), LI = torch::cat(local_idx);
    const int64_t nc_cand = P.size(0);
    auto iou = model::box_iou(txyxy, P);  // [num_gt, nc_cand]
    auto iou_loss = -torch::log(iou + 1e-8);
    auto topk = std::get<0>(iou.topk(std::min<int64_t>(10, nc_cand), 1));
    auto dyn_k = topk.sum(1).to(torch::kInt).clamp_min(1);
    auto onehot = torch::one_hot(this_t.select(1, 1).to(torch::kLong), opt.nc).to(torch::kFloat);
    auto prob = (C.sigmoid().unsqueeze(0) * O.sigmoid().unsqueeze(0)).sqrt().expand({num_gt, nc_cand, opt.nc});
    auto logit = torch::log(prob / (1 - prob));
    auto cls_cost = torch::binary_cross_entropy_with_logits(
                        logit, onehot.unsqueeze(1).expand({num_gt, nc_cand, opt.nc}), {}, {},
                        at::Reduction::None)
                        .sum(-1);
    auto cost = cls_cost + 3.0 * iou_loss;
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
    auto fg_mask = match.sum(0) > 0;
    auto fg_cols = torch::nonzero(fg_mask).view(-1);
    auto matched_gt = match.index({Slice(), fg_cols}).argmax(0);  // row within this_t
    auto Lf = L.index({fg_cols}), LIf = LI.index({fg_cols});
    auto rows_global = trows.index({matched_gt});
    for (size_t i = 0; i < nl; ++i) {
      auto sel = torch::nonzero(Lf == (int64_t)i).view(-1);
      if (sel.numel() == 0) continue;
      keep_idx[i].push_back(LIf.index({sel}));
      keep_row[i].push_back(rows_global.index({sel}));
    }
  }

  std::vector<LevelAssignment> out(nl);
  for (size_t i = 0; i < nl; ++i) {
    auto& la = cand[i].la;
    const int64_t ny = levels[i].size(2), nx = levels[i].size(3);
    torch::Tensor idx = keep_idx[i].empty() ? torch::zeros({0}, lopt) : torch::cat(keep_idx[i]);
    torch::Tensor rows = keep_row[i].empty() ? torch::zeros({0}, lopt) : torch::cat(keep_row[i]);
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
    out[i] = o;
  }
  return out;
}

}  // namespace omnidist::loss
