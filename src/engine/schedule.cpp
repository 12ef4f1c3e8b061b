#include "omnidist/engine/schedule.hpp"

#include <algorithm>
#include <cmath>

#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"

namespace omnidist::engine {

ScheduleOptions ScheduleOptions::from_config(const Config& cfg) {
  ScheduleOptions so;
  so.lr0 = cfg.get<double>("hyp.lr0");
  so.lrf = cfg.get<double>("hyp.lrf");
  so.momentum = cfg.get<double>("hyp.momentum");
  so.warmup_epochs = cfg.get<double>("hyp.warmup_epochs");
  so.warmup_min_iters = cfg.get<int>("hyp.warmup_min_iters");
  so.warmup_momentum = cfg.get<double>("hyp.warmup_momentum");
  so.warmup_bias_lr = cfg.get<double>("hyp.warmup_bias_lr");
  so.epochs = cfg.get<int>("train.epochs");
  so.kind = cfg.get<std::string>("train.scheduler");
  so.batch = cfg.get<int>("train.batch");
  so.nbs = cfg.get<int>("train.nbs");
  return so;
}

double interp(double x, double x0, double x1, double y0, double y1) {
  if (x <= x0) return y0;
  if (x >= x1) return y1;
  return y0 + (y1 - y0) * (x - x0) / (x1 - x0);
}

Schedule::Schedule(ScheduleOptions o, int nb) : o_(std::move(o)), nb_(std::max(1, nb)) {
  if (o_.kind != "cosine" && o_.kind != "linear")
    throw ConfigError("train.scheduler", "unknown scheduler '" + o_.kind + "' (cosine|linear)");
  nw_ = std::max(static_cast<int>(std::nearbyint(o_.warmup_epochs * nb_)), o_.warmup_min_iters);
}

double Schedule::lr_factor(int epoch) const {
  const double e = epoch, n = o_.epochs;
  if (o_.kind == "cosine") return ((1 - std::cos(e * M_PI / n)) / 2) * (o_.lrf - 1) + 1;
  return (1 - e / std::max(1.0, n - 1)) * (1.0 - o_.lrf) + o_.lrf;
}

int Schedule::accumulate() const {
  return std::max(static_cast<int>(std::nearbyint(double(o_.nbs) / o_.batch)), 1);
}

StepSettings Schedule::at(int epoch, long ni) const {
  StepSettings s;
  const double target = o_.lr0 * lr_factor(epoch);
  if (nw_ > 0 && ni <= nw_) {  // YOLOv7: `if ni <= nw`; nw = 0 turns warmup off
    s.accumulate = std::max(1, static_cast<int>(std::nearbyint(interp(ni, 0, nw_, 1, double(o_.nbs) / o_.batch))));
    for (int j = 0; j < kParamGroups; ++j) s.lr[j] = interp(ni, 0, nw_, j == kBias ? o_.warmup_bias_lr : 0.0, target);
    s.momentum = interp(ni, 0, nw_, o_.warmup_momentum, o_.momentum);
  } else {
    s.accumulate = accumulate();
    for (double& l : s.lr) l = target;
    s.momentum = o_.momentum;
  }
  return s;
}

}  // namespace omnidist::engine
