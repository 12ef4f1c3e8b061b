// set_compute_dtype: the model cast for low-precision inference.
#include <set>

#include "omnidist/core/error.hpp"
#include "omnidist/model/device_precision.hpp"

namespace omnidist::model {

void set_compute_dtype(YoloImpl& m, torch::Dtype dtype) {
  OD_CHECK(dtype == torch::kFloat || dtype == torch::kBFloat16 || dtype == torch::kHalf,
           "set_compute_dtype: fp32, bf16 or fp16 only");
  torch::NoGradGuard ng;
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
  auto w = m.model->ptr(0)->parameters();
  return w.empty() ? torch::kFloat : w.front().scalar_type();
}

}  // namespace omnidist::model
