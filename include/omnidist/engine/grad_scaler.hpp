#pragma once
// Dynamic loss scaling for fp16 training (the C++ API has no GradScaler):
// the loss is multiplied by S before backward so that small fp16 gradients do
// not flush to zero; before the optimizer step the gradients are divided by S
// and checked, a step with inf/NaN gradients is skipped and S halves, and
// after `growth_interval` good steps S doubles. Defaults as PyTorch's
// torch.cuda.amp.GradScaler. bf16 has fp32's range and needs none of this.
#include <torch/torch.h>

#include <vector>

namespace omnidist::engine {

class GradScaler {
 public:
  explicit GradScaler(bool enabled = false, double init_scale = 65536.0, double growth_factor = 2.0,
                      double backoff_factor = 0.5, int growth_interval = 2000);
  bool enabled() const { return enabled_; }
  double scale() const { return enabled_ ? scale_ : 1.0; }
  /// loss · S (the loss itself when disabled).
  torch::Tensor scale(const torch::Tensor& loss) const { return enabled_ ? loss * scale_ : loss; }
  /// Divides the gradients by S in place; false when any is inf/NaN (skip the
  /// step). Always true when disabled.
  bool unscale(const std::vector<torch::Tensor>& params) const;
  /// After each optimizer step (taken or skipped): backs off or grows S.
  void update(bool grads_finite);

 private:
  bool enabled_;
  double scale_, growth_, backoff_;
  int interval_, good_steps_ = 0;
};

}  // namespace omnidist::engine
