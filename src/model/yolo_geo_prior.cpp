// The model's side of the geometric-prior distance head (model/geo_prior.hpp):
// building it and applying it to the Detect levels in forward().
#include "omnidist/core/error.hpp"
#include "omnidist/model/yolo.hpp"

namespace omnidist::model {

void check_geo_prior_options(const YoloOptions& o) {
  const auto& h = o.distance_head();
  if (h.kind() != DistanceHeadKind::kGeometricPrior) {
    OD_CHECK(!h.prior_polar(), "YoloOptions: prior_polar needs distance_head 'geometric_prior'");
    return;
  }
  OD_CHECK(o.distance(), "YoloOptions: distance_head 'geometric_prior' needs the distance output");
  OD_CHECK(h.prior_log_range() > 0, "YoloOptions: prior_log_range must be > 0, got ", h.prior_log_range());
  OD_CHECK(h.prior_height() == PriorHeight::kNominal || o.camera_height(),
           "YoloOptions: prior_height 'predicted' needs the camera-height head");
}

void YoloImpl::build_geo_prior() {
  if (options_.distance_head().kind() != DistanceHeadKind::kGeometricPrior) return;
  geo_prior = register_module("geo_prior", GeoPrior());
  // o = 0 at step 0: the hybrid starts as Y7-Geo where the prior exists.
  auto d = detect();
  for (int64_t i = 0; i < d->nl(); ++i)
    zero_distance_rows(*d->m[i]->as<torch::nn::Conv2dImpl>(), d->na(), d->no(), layout_.channel(Extra::kDistance));
  if (!options_.distance_head().prior_polar()) return;
  namespace nn = torch::nn;
  prior_polar_head = register_module(
      "prior_polar", nn::Sequential(nn::Linear(kGeoPriorPolarFeatures, 16), nn::Tanh(), nn::Linear(16, 1)));
  // Zero output layer: the polar term starts at 0, so step 0 stays Y7-Geo.
  torch::NoGradGuard ng;
  auto* last = prior_polar_head[2]->as<nn::LinearImpl>();
  last->weight.zero_();
  last->bias.zero_();
}

void YoloImpl::set_geo_prior(const GeoPriorTable& t) {
  OD_CHECK(!geo_prior.is_empty(), "set_geo_prior: the model's distance_head is '",
           to_string(options_.distance_head().kind()), "'");
  geo_prior->set(t);
}

std::vector<torch::Tensor> YoloImpl::apply_prior(const std::vector<torch::Tensor>& levels, int64_t in_h, int64_t in_w,
                                                 const torch::Tensor& height_logit) const {
  GeoPriorHeadOptions o;
  o.channel = layout_.channel(Extra::kDistance);
  const auto& dh = options_.distance_head();
  o.log_range = dh.prior_log_range();
  o.d_max = dh.d_max();
  o.log_norm = dh.norm() == DistanceNorm::kLog;
  torch::Tensor height;
  if (dh.prior_height() == PriorHeight::kPredicted) {
    OD_CHECK(height_logit.defined(), "geo prior: prior_height 'predicted' without a height head output");
    height = height_logit.to(torch::kFloat).sigmoid() * options_.height_head().h_max();
  }
  torch::Tensor decoded, polar;
  {
    torch::NoGradGuard ng;  // boxes and their polar position are inputs, not trained by the distance term
    decoded = detect()->decode(levels);
    if (!prior_polar_head.is_empty())
      polar = geo_prior->polar_features(decoded.narrow(-1, 0, 4).to(torch::kFloat), in_h, in_w);
  }
  torch::Tensor offset;
  if (polar.defined()) {  // in the head's dtype (a bf16 training copy), back to fp32 for the prior
    const auto dt = prior_polar_head->parameters().front().scalar_type();
    torch::nn::Sequential head = prior_polar_head;  // a handle: Sequential::forward is not const
    offset = head->forward(polar.to(dt)).squeeze(-1).to(torch::kFloat);  // [B, A]
  }
  return apply_geo_prior(levels, decoded, *geo_prior, o, in_h, in_w, height, offset);
}

}  // namespace omnidist::model
