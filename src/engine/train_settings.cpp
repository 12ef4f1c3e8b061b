#include "omnidist/engine/train_settings.hpp"

#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"

namespace omnidist::engine {

TrainSettings TrainSettings::from_config(const Config& cfg) {
  TrainSettings s;
  s.freeze_bn = cfg.get<bool>("train.freeze_bn");
  s.grad_clip = cfg.get<double>("train.grad_clip");
  s.max_bad_steps = cfg.get<int>("train.max_bad_steps");
  s.val_interval = cfg.get<int>("train.val_interval");
  s.save_period = cfg.get<int>("train.save_period");
  s.patience = cfg.get<int>("train.patience");
  s.sync_bn = cfg.get<bool>("distributed.sync_bn");
  s.plots = cfg.get<bool>("train.plots");
  s.tensorboard = cfg.get<bool>("train.tensorboard");
  s.precision = cfg.get<std::string>("train.precision");
  const std::string mode = cfg.get<std::string>("train.precision_mode");
  if (mode != "auto" && mode != "copy" && mode != "autocast")
    throw ConfigError("train.precision_mode", "must be auto, copy or autocast, not '" + mode + "'");
  s.precision_mode = mode == "copy" ? PrecisionMode::kCopy : mode == "autocast" ? PrecisionMode::kAutocast : PrecisionMode::kAuto;
  const std::string best = cfg.get<std::string>("train.best_precision");
  if (best != "fp32" && best != "fp16") throw ConfigError("train.best_precision", "must be fp32 or fp16, not '" + best + "'");
  s.best_fp16 = best == "fp16";
  s.run_name = cfg.get<std::string>("name");
  s.fitness_dist_weight = cfg.get<double>("train.fitness_dist_weight");
  s.eval = EvalOptions::from_config(cfg);
  return s;
}

}  // namespace omnidist::engine
