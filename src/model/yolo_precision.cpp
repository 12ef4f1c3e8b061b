// set_compute_dtype: the model cast for low-precision inference.
#include <algorithm>
#include <set>

#include "omnidist/core/error.hpp"
#include "omnidist/model/device_precision.hpp"

namespace omnidist::model {

void set_compute_dtype(YoloImpl& m, torch::Dtype dtype, int fp32_stem_layers) {
  OD_CHECK(dtype == torch::kFloat || dtype == torch::kBFloat16 || dtype == torch::kHalf,
           "set_compute_dtype: fp32, bf16 or fp16 only");
  OD_CHECK(fp32_stem_layers >= 0, "set_compute_dtype: fp32_stem_layers must be >= 0, got ", fp32_stem_layers);
  torch::NoGradGuard ng;
  if (dtype == torch::kBFloat16 && !m.parameters().empty() && m.parameters().front().is_cpu()) ensure_cpu_bf16_kernels();
  // The output layers stay fp32 (never rounded through the low dtype): the
  // Detect 1x1 convolutions and the height head are <1 % of the FLOPs, and in
  // bf16 their 8-bit outputs moved the mean distance error of an fp32
  // checkpoint by up to 3 % (docs/performance.md). The geometric prior's lens
  // table, calibration and rotation run on the fp32 decode (bf16 would put
  // 459 px at 460 and 30 m at 30.1 m); so do the anchors.
  std::set<const void*> keep;
  auto keep_all = [&](const std::vector<torch::Tensor>& ts) {
    for (const auto& t : ts) keep.insert(t.unsafeGetTensorImpl());
  };
  keep_all(m.detect()->parameters());
  keep_all(m.detect()->buffers());
  if (!m.height_head.is_empty()) keep_all(m.height_head->parameters());
  if (!m.geo_prior.is_empty()) keep_all(m.geo_prior->buffers());
  if (!m.prior_polar_head.is_empty()) keep_all(m.prior_polar_head->parameters());
  // The stem: the layers that see the raw image (kDefaultFp32StemLayers).
  const int stem = std::min<int>(fp32_stem_layers, int(m.layers().size()) - 1);
  for (int i = 0; i < stem; ++i) {
    keep_all(m.model->ptr(i)->parameters());
    keep_all(m.model->ptr(i)->buffers());
  }
  auto cast = [&](torch::Tensor& t) {
    if (!t.is_floating_point()) return;
    const auto want = keep.count(t.unsafeGetTensorImpl()) ? torch::kFloat : dtype;
    if (t.scalar_type() != want) t.set_data(t.data().to(want));
  };
  for (auto& p : m.parameters()) cast(p);
  // BN running statistics follow their weights (an unfused bf16 model's
  // batch norm wants them in its dtype).
  for (auto& b : m.buffers()) cast(b);
}

torch::Dtype compute_dtype(const YoloImpl& m) {
  // The stem and Detect may stay fp32; the last layer before Detect with
  // weights is in the body's dtype.
  const auto& layers = m.layers();
  for (int i = int(layers.size()) - 1; i >= 0; --i) {
    if (layers[i].kind == LayerInfo::kDetect) continue;
    if (auto w = m.model->ptr(i)->parameters(); !w.empty()) return w.front().scalar_type();
  }
  return torch::kFloat;
}

}  // namespace omnidist::model
