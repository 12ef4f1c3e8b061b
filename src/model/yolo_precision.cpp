// set_compute_dtype: the model cast for low-precision inference.
#include "omnidist/core/error.hpp"
#include "omnidist/model/device_precision.hpp"

namespace omnidist::model {

void set_compute_dtype(YoloImpl& m, torch::Dtype dtype) {
  OD_CHECK(dtype == torch::kFloat || dtype == torch::kBFloat16 || dtype == torch::kHalf,
           "set_compute_dtype: fp32, bf16 or fp16 only");
  torch::NoGradGuard ng;
  for (auto& p : m.parameters())
    if (p.is_floating_point()) p.set_data(p.data().to(dtype));
  for (auto& kv : m.named_buffers()) {
    auto& b = kv.value();
    // Anchors stay fp32 (459 px is 460 in bf16); BN running stats follow the
    // weights (an unfused bf16 model's batch norm wants them in its dtype).
    if (!b.is_floating_point() || kv.key().find("anchor") != std::string::npos) continue;
    b.set_data(b.data().to(dtype));
  }
}

torch::Dtype compute_dtype(const YoloImpl& m) {
  auto w = m.model->ptr(0)->parameters();
  return w.empty() ? torch::kFloat : w.front().scalar_type();
}

}  // namespace omnidist::model
