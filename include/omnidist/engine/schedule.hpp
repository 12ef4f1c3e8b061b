#pragma once
// YOLOv7's learning-rate and momentum schedule, as pure functions so that a
// test can pin the values at chosen iterations and resume can recompute them.
//   lr_factor(epoch): one-cycle cosine 1 → lrf, or linear 1 → lrf.
//   warmup (iteration ni < nw): bias group lr from warmup_bias_lr, other groups
//   from 0, to lr0·lr_factor(epoch); momentum from warmup_momentum to momentum;
//   gradient accumulation from 1 to nbs/batch. Rounding is half-to-even, as
//   numpy/Python round in the reference.
#include <string>

namespace omnidist {
class Config;
}

namespace omnidist::engine {

struct ScheduleOptions {
  double lr0 = 0.01, lrf = 0.1, momentum = 0.937;
  double warmup_epochs = 3, warmup_momentum = 0.8, warmup_bias_lr = 0.1;
  int warmup_min_iters = 1000;
  int epochs = 300;
  std::string kind = "cosine";  ///< cosine | linear
  int batch = 16, nbs = 64;

  /// hyp.lr0, lrf, momentum, warmup_*; train.epochs, scheduler, batch, nbs.
  static ScheduleOptions from_config(const Config& cfg);
};

/// Parameter groups in YOLOv7 order (engine/optimizer.hpp builds them).
enum ParamGroup { kNoDecay = 0, kDecay = 1, kBias = 2 };
inline constexpr int kParamGroups = 3;

struct StepSettings {
  double lr[kParamGroups];
  double momentum;
  int accumulate;
};

class Schedule {
 public:
  Schedule(ScheduleOptions o, int batches_per_epoch);
  double lr_factor(int epoch) const;
  /// Number of warmup iterations: max(round(warmup_epochs·nb), warmup_min_iters).
  int warmup_iters() const { return nw_; }
  /// Settings for global iteration ni = i + nb·epoch.
  StepSettings at(int epoch, long ni) const;
  /// Accumulation outside warmup: max(round(nbs / batch), 1).
  int accumulate() const;
  const ScheduleOptions& options() const { return o_; }

 private:
  ScheduleOptions o_;
  int nb_, nw_;
};

/// Linear interpolation of x on [x0, x1] → [y0, y1] (numpy.interp, clamped).
double interp(double x, double x0, double x1, double y0, double y1);

}  // namespace omnidist::engine
