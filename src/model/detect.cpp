#include "omnidist/model/detect.hpp"

#include <cmath>

#include "omnidist/core/error.hpp"

namespace omnidist::model {
namespace nn = torch::nn;

void DetectImpl::reset() {
  const auto& o = options;
  OD_CHECK(!o.anchors().empty() && o.anchors()[0].size() >= 2, "Detect: no anchors");
  OD_CHECK(int64_t(o.ch().size()) == nl(), "Detect: ", o.ch().size(), " inputs for ", nl(), " anchor levels");
  OD_CHECK(int64_t(o.strides().size()) == nl(), "Detect: ", o.strides().size(), " strides for ", nl(), " levels");
  m = register_module("m", nn::ModuleList());
  for (auto c : o.ch()) m->push_back(nn::Conv2d(nn::Conv2dOptions(c, no() * na(), 1)));
  if (o.implicit() && !fused_) {
    ia = register_module("ia", nn::ModuleList());
    im = register_module("im", nn::ModuleList());
    for (auto c : o.ch()) {
      ia->push_back(ImplicitA(c));
      im->push_back(ImplicitM(no() * na()));
    }
  }
  auto a = torch::empty({nl(), na(), 2});
  for (int64_t l = 0; l < nl(); ++l)
    for (int64_t j = 0; j < na(); ++j)
      for (int64_t d = 0; d < 2; ++d) a[l][j][d] = o.anchors()[l][2 * j + d];
  auto stride = torch::tensor(o.strides(), torch::kFloat).view({-1, 1, 1});
  anchor_grid = register_buffer("anchor_grid", a.clone().view({nl(), 1, na(), 1, 1, 2}));
  anchors = register_buffer("anchors", a / stride);
}

std::vector<torch::Tensor> DetectImpl::forward(const std::vector<torch::Tensor>& xs) {
  OD_CHECK(int64_t(xs.size()) == nl(), "Detect: expected ", nl(), " inputs, got ", xs.size());
  std::vector<torch::Tensor> out;
  out.reserve(xs.size());
  for (int64_t i = 0; i < nl(); ++i) {
    // A bf16/fp16 model keeps its head in fp32 (set_compute_dtype): the
    // features are cast up here, so the logits carry 24 bits, not 8.
    auto* conv = m[i]->as<nn::Conv2dImpl>();
    torch::Tensor x = xs[i].scalar_type() == conv->weight.scalar_type() ? xs[i] : xs[i].to(conv->weight.scalar_type());
    const bool imp = options.implicit() && !fused_;
    if (imp) x = ia[i]->as<ImplicitAImpl>()->forward(x);
    const torch::Tensor features = x;
    x = conv->forward(x);
    if (!options.detached_rows().empty() && torch::GradMode::is_enabled() && features.requires_grad()) {
      std::vector<int64_t> rows;
      for (int64_t a = 0; a < na(); ++a)
        for (int64_t r : options.detached_rows()) rows.push_back(a * no() + r);
      const auto idx = torch::tensor(rows, torch::TensorOptions().dtype(torch::kLong).device(x.device()));
      auto detached = torch::conv2d(features.detach(), conv->weight.index_select(0, idx), conv->bias.index_select(0, idx));
      x = x.index_copy(1, idx, detached);  // same values; the rows' gradient reaches only their weights
    }
    if (imp) x = im[i]->as<ImplicitMImpl>()->forward(x);
    const auto bs = x.size(0), ny = x.size(2), nx = x.size(3);
    out.push_back(x.view({bs, na(), no(), ny, nx}).permute({0, 1, 3, 4, 2}).contiguous());
  }
  return out;
}

torch::Tensor DetectImpl::decode(const std::vector<torch::Tensor>& levels) const {
  std::vector<torch::Tensor> z;
  z.reserve(levels.size());
  for (int64_t i = 0; i < int64_t(levels.size()); ++i) {
    const auto& x = levels[i];
    const auto bs = x.size(0), ny = x.size(2), nx = x.size(3);
    auto opts = x.options();
    auto yv = torch::arange(ny, opts).view({ny, 1}).expand({ny, nx});
    auto xv = torch::arange(nx, opts).view({1, nx}).expand({ny, nx});
    auto grid = torch::stack({xv, yv}, 2).view({1, 1, ny, nx, 2});
    auto y = x.sigmoid();
    const double s = options.strides()[i];
    auto xy = (y.narrow(-1, 0, 2) * 2.0 - 0.5 + grid) * s;
    auto wh = (y.narrow(-1, 2, 2) * 2.0).pow(2) * anchor_grid[i].to(opts.dtype());
    auto rest = y.narrow(-1, AnchorLayout::kObj, no() - AnchorLayout::kObj);
    z.push_back(torch::cat({xy, wh, rest}, -1).view({bs, -1, no()}));
  }
  return torch::cat(z, 1);
}

void DetectImpl::initialize_biases() {
  torch::NoGradGuard ng;
  const auto& o = options;
  for (int64_t i = 0; i < nl(); ++i) {
    auto conv = m[i]->as<nn::Conv2dImpl>();
    auto b = conv->bias.view({na(), no()});
    const double s = o.strides()[i];
    b.select(1, AnchorLayout::kObj).add_(std::log(8.0 / std::pow(640.0 / s, 2)));
    b.narrow(1, AnchorLayout::kCls, o.nc()).add_(std::log(0.6 / (double(o.nc()) - 0.99)));
  }
}

void DetectImpl::fuse() {
  if (fused_ || !options.implicit()) {
    fused_ = true;
    return;
  }
  torch::NoGradGuard ng;
  for (int64_t i = 0; i < nl(); ++i) {
    auto conv = m[i]->as<nn::Conv2dImpl>();
    auto a = ia[i]->as<ImplicitAImpl>()->implicit;  // [1, cin, 1, 1]
    auto mm = im[i]->as<ImplicitMImpl>()->implicit;  // [1, cout, 1, 1]
    const auto cout = conv->weight.size(0), cin = conv->weight.size(1);
    // m(x + a) = W x + (b + W a);  then · M  folds into rows of W and b.
    auto w2 = conv->weight.reshape({cout, cin});
    auto b = conv->bias + torch::matmul(w2, a.reshape({cin, 1})).squeeze(1);
    auto scale = mm.reshape({cout});
    conv->bias.copy_(b * scale);
    conv->weight.mul_(scale.view({cout, 1, 1, 1}));
  }
  unregister_module("ia");
  unregister_module("im");
  ia = nullptr;
  im = nullptr;
  fused_ = true;
}

double DetectImpl::flops(const std::vector<std::pair<int64_t, int64_t>>& hw) const {
  double f = 0;
  for (int64_t i = 0; i < nl(); ++i) {
    auto [h, w] = hw[i];
    f += conv2d_flops(*m->ptr(i)->as<nn::Conv2dImpl>(), h, w);
  }
  return f;
}

}  // namespace omnidist::model
