#include "omnidist/loss/yolo_loss.hpp"

#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/model/box_ops.hpp"

namespace omnidist::loss {

using torch::indexing::Slice;

YoloLossOptions YoloLossOptions::from_config(const Config& cfg, const model::YoloOptions& model, int nl, int imgsz) {
  YoloLossOptions o;
  WeightInputs in = WeightInputs::from_config(cfg);
  in.nc = model.nc();
  in.nl = nl;
  in.imgsz = imgsz;
  in.distance = model.distance();
  in.camera_height = model.camera_height();
  o.weights = resolve_weights(in);
  o.model = model;
  o.ota = cfg.get<int>("hyp.loss_ota") != 0;
  o.anchor_t = cfg.get<double>("hyp.anchor_t");
  o.cls_pw = cfg.get<double>("hyp.cls_pw");
  o.obj_pw = cfg.get<double>("hyp.obj_pw");
  o.fl_gamma = cfg.get<double>("hyp.fl_gamma");
  o.label_smoothing = cfg.get<double>("hyp.label_smoothing");
  o.gr = cfg.get<double>("hyp.gr");
  o.dist_nll = parse_distance_nll_mode(cfg.get<std::string>("hyp.dist_nll"));
  o.dist_nll_beta = cfg.get<double>("hyp.dist_nll_beta");
  return o;
}

YoloLoss::YoloLoss(YoloLossOptions opt, torch::Tensor anchors_px, std::vector<int64_t> strides)
    : opt_(std::move(opt)), strides_(std::move(strides)) {
  const int64_t nl = anchors_px.size(0);
  OD_CHECK((int64_t)strides_.size() == nl, "loss: ", strides_.size(), " strides for ", nl, " levels");
  auto s = torch::tensor(strides_, torch::kFloat).view({nl, 1, 1});
  anchors_grid_ = anchors_px.to(torch::kFloat) / s;
  if (opt_.balance.empty()) {
    // YOLOv7: {3: [4.0, 1.0, 0.4]}.get(nl, [4.0, 1.0, 0.25, 0.06, 0.02]); levels
    // past the fifth (which YOLOv7 cannot build) keep the last weight.
    const std::vector<double> other{4.0, 1.0, 0.25, 0.06, 0.02};
    for (int64_t i = 0; i < nl; ++i)
      opt_.balance.push_back(nl == 3 ? std::vector<double>{4.0, 1.0, 0.4}[i] : other[std::min<int64_t>(i, 4)]);
  }
  OD_CHECK((int64_t)opt_.balance.size() == nl, "loss: ", opt_.balance.size(), " balance weights for ", nl, " levels");
}

torch::Tensor YoloLoss::bce(const torch::Tensor& x, const torch::Tensor& t, double pw) const {
  auto pos = torch::tensor({pw}, x.options());
  if (opt_.fl_gamma <= 0)
    return torch::binary_cross_entropy_with_logits(x, t, {}, pos, at::Reduction::Mean);
  // Focal loss (Lin et al.), as YOLOv5/7: alpha 0.25 on the BCE.
  auto l = torch::binary_cross_entropy_with_logits(x, t, {}, pos, at::Reduction::None);
  auto p = x.sigmoid();
  auto p_t = t * p + (1 - t) * (1 - p);
  const double alpha = 0.25;
  auto af = t * alpha + (1 - t) * (1 - alpha);
  return (l * af * (1.0 - p_t).pow(opt_.fl_gamma)).mean();
}

LossResult YoloLoss::operator()(const std::vector<torch::Tensor>& levels, const torch::Tensor& targets,
                                const torch::Tensor& height_logit, const torch::Tensor& heights) const {
  OD_CHECK(levels.size() == (size_t)anchors_grid_.size(0), "loss: got ", levels.size(),
           " head levels, expected ", anchors_grid_.size(0));
  const int nc = opt_.model.nc();
  const model::AnchorLayout layout = model::anchor_layout(opt_.model);
  const bool distance = layout.has(model::Extra::kDistance);
  const auto family = opt_.model.distance_head().uncertainty();
  const int64_t no = levels[0].size(-1);
  OD_CHECK(no == layout.no(), "loss: head has ", no, " outputs per anchor, the options describe ", layout.no(), " (",
           layout.describe(), ")");
  auto dev = levels[0].device();
  auto fopt = torch::TensorOptions().dtype(torch::kFloat).device(dev);
  auto t = targets.to(fopt);
  AssignOptions ao{opt_.anchor_t, nc};
  auto anchors = anchors_grid_.to(dev);
  auto assign = opt_.ota ? assign_ota(levels, t, anchors, strides_, ao) : assign_3_positive(levels, t, anchors, ao);

  const double cp = 1.0 - 0.5 * opt_.label_smoothing, cn = 0.5 * opt_.label_smoothing;
  auto lbox = torch::zeros({}, fopt), lobj = torch::zeros({}, fopt), lcls = torch::zeros({}, fopt);
  auto ldist = torch::zeros({}, fopt), lheight = torch::zeros({}, fopt);
  int64_t n_matched = 0;
  for (size_t i = 0; i < levels.size(); ++i) {
    const auto& pi = levels[i];
    const auto& la = assign[i];
    auto tobj = torch::zeros(pi.sizes().slice(0, 4), pi.options().dtype(torch::kFloat));
    const int64_t n = la.size();
    n_matched += n;
    if (n > 0) {
      auto ps = pi.index({la.b, la.a, la.gj, la.gi}).to(torch::kFloat);  // [n, no]
      auto pxy = ps.index({Slice(), Slice(0, 2)}).sigmoid() * 2 - 0.5;
      auto pwh = (ps.index({Slice(), Slice(2, 4)}).sigmoid() * 2).pow(2) * la.anchors;
      auto iou = model::bbox_ciou(torch::cat({pxy, pwh}, 1), la.tbox);
      lbox = lbox + (1.0 - iou).mean();
      tobj.index_put_({la.b, la.a, la.gj, la.gi}, (1.0 - opt_.gr) + opt_.gr * iou.detach().clamp_min(0));
      if (nc > 1) {
        auto tc = torch::full({n, nc}, cn, fopt);
        tc.index_put_({torch::arange(n, fopt.dtype(torch::kLong)), la.tcls}, cp);
        lcls = lcls + bce(ps.index({Slice(), Slice(layout.kCls, layout.cls_end())}), tc, opt_.cls_pw);
      }
      if (distance) {
        auto known = la.tdist >= 0;
        if (known.any().item<bool>()) {
          auto pd = ps.index({known, layout.channel(model::Extra::kDistance)}).sigmoid();
          // Targets beyond d_max clip to 1, as the forks (the sigmoid cannot pass it).
          auto td = model::normalize_distance(la.tdist.index({known}), opt_.model.distance_head()).clamp(0.0, 1.0);
          if (layout.has(model::Extra::kDistanceScale)) {
            auto p = ps.index({known, layout.channel(model::Extra::kDistanceScale)}).sigmoid();
            auto log_b = p * (model::kLogScaleMax - model::kLogScaleMin) + model::kLogScaleMin;
            ldist = ldist + distance_uncertainty_loss(td, pd, log_b, family, opt_.dist_nll, opt_.dist_nll_beta);
          } else {
            ldist = ldist + (pd - td).abs().mean();
          }
        }
      }
    }
    lobj = lobj + bce(pi.select(-1, layout.kObj).to(torch::kFloat), tobj, opt_.obj_pw) * opt_.balance[i];
  }
  if (opt_.model.camera_height() && height_logit.defined() && heights.defined()) {
    auto h = heights.to(fopt).view(-1);
    auto known = h >= 0;
    if (known.any().item<bool>()) {
      auto ph = height_logit.to(torch::kFloat).view(-1).index({known}).sigmoid();
      lheight = (ph - h.index({known}) / opt_.model.height_head().h_max()).abs().mean();
    }
  }
  const auto& w = opt_.weights;
  lbox = lbox * w.box;
  lobj = lobj * w.obj;
  lcls = lcls * w.cls;
  ldist = ldist * w.dist;
  lheight = lheight * w.height;
  const double bs = static_cast<double>(levels[0].size(0));
  LossResult r;
  r.total = (lbox + lobj + lcls + ldist + lheight) * bs;
  r.items = torch::stack({lbox, lobj, lcls, ldist, lheight}).detach();
  r.n_matched = n_matched;
  return r;
}

}  // namespace omnidist::loss
