#include "omnidist/model/geo_prior.hpp"

#include <cmath>

#include "omnidist/core/error.hpp"

namespace omnidist::model {

GeoPriorImpl::GeoPriorImpl() { reset(); }

void GeoPriorImpl::reset() {
  lut = register_buffer("lut", torch::zeros({kGeoPriorLutSize}));
  params = register_buffer("params", torch::zeros({8}));
  rot = register_buffer("rot", torch::eye(3));
}

void GeoPriorImpl::set(const GeoPriorTable& t) {
  OD_CHECK(int64_t(t.theta.size()) == kGeoPriorLutSize, "geo prior: table has ", t.theta.size(),
           " entries, expected ", kGeoPriorLutSize);
  OD_CHECK(t.r_step > 0 && t.width > 0 && t.height > 0 && t.camera_height > 0,
           "geo prior: bad calibration (r_step ", t.r_step, ", size ", t.width, "x", t.height, ", height ",
           t.camera_height, ")");
  torch::NoGradGuard ng;
  auto cpu = torch::TensorOptions().dtype(torch::kDouble);
  lut.copy_(torch::tensor(t.theta, cpu).to(lut.options()));
  std::vector<double> p{t.cx, t.cy, double(t.width), double(t.height), t.r_step, t.camera_height, 1.0, 0.0};
  params.copy_(torch::tensor(p, cpu).to(params.options()));
  std::vector<double> r(t.rotation.begin(), t.rotation.end());
  rot.copy_(torch::tensor(r, cpu).view({3, 3}).to(rot.options()));
}

bool GeoPriorImpl::ready() const { return params[6].item<double>() > 0.5; }

GeoPriorImpl::FootOffset GeoPriorImpl::foot_offset(const torch::Tensor& boxes, int64_t in_h, int64_t in_w) const {
  OD_CHECK(boxes.size(-1) == 4, "geo prior: boxes must end in 4 (cx, cy, w, h), got ", boxes.sizes());
  // A handful of scalars: read once on the host (buffers are tiny).
  const auto p = params.to(torch::kCPU, torch::kDouble);
  const auto pa = p.accessor<double, 1>();
  const double cx = pa[0], cy = pa[1], W = pa[2], H = pa[3], r_step = pa[4];
  OD_CHECK(pa[6] > 0.5, "geo prior: no calibration set (engine::set_geo_prior)");
  const double scale = std::min(double(in_w) / W, double(in_h) / H);
  const double padx = 0.5 * (double(in_w) - W * scale), pady = 0.5 * (double(in_h) - H * scale);

  const auto b = boxes.to(lut.scalar_type());
  // Network px → calibration px; the clamp commutes with this increasing map.
  auto bx = (b.select(-1, 0) - padx) / scale, by = (b.select(-1, 1) - pady) / scale;
  auto hw = b.select(-1, 2) * (0.5 / scale), hh = b.select(-1, 3) * (0.5 / scale);
  auto fx = torch::max(torch::min(torch::full_like(bx, cx), bx + hw), bx - hw);
  auto fy = torch::max(torch::min(torch::full_like(by, cy), by + hh), by - hh);
  return {fx - cx, fy - cy, r_step * double(kGeoPriorLutSize - 1)};
}

torch::Tensor GeoPriorImpl::polar_features(const torch::Tensor& boxes, int64_t in_h, int64_t in_w) const {
  const auto f = foot_offset(boxes, in_h, in_w);
  auto r = torch::sqrt(f.dx * f.dx + f.dy * f.dy);
  auto rho = r / f.r_end;
  auto at_pp = r < 1e-6;
  auto rs = torch::where(at_pp, torch::ones_like(r), r);
  auto c = torch::where(at_pp, torch::ones_like(r), f.dx / rs), s = torch::where(at_pp, torch::zeros_like(r), f.dy / rs);
  return torch::stack({rho, rho * rho, c, s}, -1).to(torch::kFloat);
}

std::pair<torch::Tensor, torch::Tensor> GeoPriorImpl::unit_distance(const torch::Tensor& boxes, int64_t in_h,
                                                                    int64_t in_w) const {
  const auto f = foot_offset(boxes, in_h, in_w);
  const auto& dx = f.dx;
  const auto& dy = f.dy;
  auto r = torch::sqrt(dx * dx + dy * dy);
  const double r_last = f.r_end;
  auto valid = (r > 1e-6) & (r < r_last);
  // θ(r) by linear interpolation in u on the table's grid r = r_end·u(2 − u)
  // (engine::geo_prior_table): u = 1 − √(1 − r/r_end).
  auto q = (1.0 - r / r_last).clamp_min(0.0);
  auto u = ((1.0 - torch::sqrt(q)) * double(kGeoPriorLutSize - 1)).clamp(0.0, double(kGeoPriorLutSize - 1) - 1e-6);
  auto i0 = u.floor();
  auto t = u - i0;
  auto idx = i0.to(torch::kLong).clamp(0, kGeoPriorLutSize - 2);
  auto th0 = lut.index_select(0, idx.flatten()).view(idx.sizes());
  auto th1 = lut.index_select(0, (idx + 1).flatten()).view(idx.sizes());
  auto theta = th0 + (th1 - th0) * t;
  auto rs = torch::where(valid, r, torch::ones_like(r));
  auto st = torch::sin(theta) / rs;
  auto c0 = st * dx, c1 = st * dy, c2 = torch::cos(theta);
  auto R = rot.to(c0.scalar_type());
  auto w0 = R[0][0] * c0 + R[0][1] * c1 + R[0][2] * c2;
  auto w1 = R[1][0] * c0 + R[1][1] * c1 + R[1][2] * c2;
  auto w2 = R[2][0] * c0 + R[2][1] * c1 + R[2][2] * c2;
  // As geometry::Camera::pixel_to_ground: a ray at or above the horizon misses.
  valid = valid & (w2 > 1e-12) & torch::isfinite(theta);
  auto g = torch::sqrt(w0 * w0 + w1 * w1) / torch::where(valid, w2, torch::ones_like(w2));
  g = torch::where(valid, g, torch::ones_like(g));
  return {g, valid};
}

std::vector<torch::Tensor> apply_geo_prior(const std::vector<torch::Tensor>& levels, const torch::Tensor& decoded,
                                           const GeoPriorImpl& prior, const GeoPriorHeadOptions& o, int64_t in_h,
                                           int64_t in_w, const torch::Tensor& height, const torch::Tensor& logit_offset) {
  const int64_t B = decoded.size(0);
  torch::Tensor g, valid;
  {
    torch::NoGradGuard ng;  // the prior does not move the boxes
    auto boxes = decoded.detach().narrow(-1, 0, 4).to(torch::kFloat);
    std::tie(g, valid) = prior.unit_distance(boxes, in_h, in_w);  // [B, A]
  }
  torch::Tensor h = height.defined() ? height.to(torch::kFloat).view({B, 1})
                                     : prior.params[5].to(torch::kFloat).view({1, 1}).expand({B, 1});
  // Only where valid: an invalid g is 1, so d_prior stays finite there.
  auto d_prior = torch::clamp_max(g.to(h.device()) * h, o.d_max);
  const double eps = 1e-6;
  std::vector<torch::Tensor> out;
  out.reserve(levels.size());
  int64_t off = 0;
  for (const auto& x : levels) {
    const auto na = x.size(1), ny = x.size(2), nx = x.size(3), no = x.size(4);
    const int64_t n = na * ny * nx;
    auto dp = d_prior.narrow(1, off, n).reshape({B, na, ny, nx});
    auto v = valid.narrow(1, off, n).reshape({B, na, ny, nx}).to(x.device());
    auto logit = x.select(-1, o.channel).to(torch::kFloat);
    auto corr = logit_offset.defined() ? logit + logit_offset.narrow(1, off, n).reshape({B, na, ny, nx}) : logit;
    off += n;
    auto d = dp * torch::exp(o.log_range * torch::tanh(corr));
    auto y = o.log_norm ? torch::log1p(d) / std::log(o.d_max + 1.0) : d / o.d_max;
    // Clamp the value, not the gradient (straight through), so a prior beyond
    // d_max can still be pulled back.
    y = y - (y - y.clamp(eps, 1.0 - eps)).detach();
    auto z = torch::where(v, torch::log(y) - torch::log1p(-y), logit).to(x.scalar_type());
    std::vector<torch::Tensor> parts{x.narrow(-1, 0, o.channel), z.unsqueeze(-1)};
    if (o.channel + 1 < no) parts.push_back(x.narrow(-1, o.channel + 1, no - o.channel - 1));
    out.push_back(torch::cat(parts, -1));
  }
  OD_CHECK(off == decoded.size(1), "geo prior: levels hold ", off, " anchors, decoded ", decoded.size(1));
  return out;
}

void zero_distance_rows(torch::nn::Conv2dImpl& conv, int64_t na, int64_t no, int64_t channel) {
  torch::NoGradGuard ng;
  for (int64_t a = 0; a < na; ++a) {
    conv.weight[a * no + channel].zero_();
    if (conv.bias.defined()) conv.bias[a * no + channel].zero_();
  }
}

}  // namespace omnidist::model
