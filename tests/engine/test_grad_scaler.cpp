// Dynamic loss scaling (fp16 training): scale, unscale, skip on inf, back off, grow.
#include "catch_torch.hpp"

#include <limits>

#include "omnidist/engine/grad_scaler.hpp"

using omnidist::engine::GradScaler;

TEST_CASE("GradScaler scales the loss, unscales gradients and adapts its scale", "[engine][precision]") {
  auto w = torch::full({3}, 2.0, torch::requires_grad());
  GradScaler s(true, 1024.0, 2.0, 0.5, /*growth_interval=*/2);
  auto loss = (w * w).sum();  // d/dw = 2w = 4
  auto scaled = s.scale(loss);
  CHECK(scaled.item<double>() == Approx(loss.item<double>() * 1024.0));
  scaled.backward();
  CHECK(w.grad()[0].item<double>() == Approx(4.0 * 1024.0));
  CHECK(s.unscale({w}));
  CHECK(w.grad()[0].item<double>() == Approx(4.0));  // the true gradient again
  s.update(true);
  CHECK(s.scale() == 1024.0);
  s.update(true);
  CHECK(s.scale() == 2048.0);  // grows after growth_interval good steps

  w.mutable_grad().fill_(std::numeric_limits<float>::infinity());
  CHECK_FALSE(s.unscale({w}));  // overflow: the step must be skipped
  s.update(false);
  CHECK(s.scale() == 1024.0);
  w.mutable_grad()[1] = std::numeric_limits<float>::quiet_NaN();
  CHECK_FALSE(s.unscale({w}));

  GradScaler off;  // disabled (fp32 / bf16): an identity
  CHECK(off.scale() == 1.0);
  CHECK(off.scale(loss).item<double>() == loss.item<double>());
  CHECK(off.unscale({w}));
}
