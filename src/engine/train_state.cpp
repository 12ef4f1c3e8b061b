// Trainer checkpoints: everything needed to continue bit-for-bit at an epoch
// boundary — model, EMA (and its update count), optimizer state, schedule
// position, best fitness, patience counter and the torch RNG state. The
// loader needs no state: its order and augmentation are a function of
// (seed, epoch, index).
#include <ATen/CPUGeneratorImpl.h>
#include <spdlog/spdlog.h>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/engine/trainer.hpp"
#include "omnidist/model/checkpoint.hpp"

namespace omnidist::engine {

void Trainer::save_checkpoint(const std::string& path) {
  model::CheckpointData d;
  d.config_yaml = cfg.dump();
  d.epoch = start_epoch;
  d.model = model.ptr();
  if (ema) d.ema = std::dynamic_pointer_cast<model::YoloImpl>(ema->module());
  d.optimizer = optimizer.get();
  d.ints["global_iter"] = global_iter;
  d.ints["last_opt_step"] = last_opt_step;
  d.ints["ema_updates"] = ema ? ema->updates() : 0;
  d.ints["bad_steps"] = bad_steps;
  d.ints["best_epoch"] = best_epoch;
  d.ints["epochs_without_improvement"] = epochs_without_improvement;
  d.doubles["best_fitness"] = best_fitness;
  d.tensors["rng_cpu"] = at::detail::getDefaultCPUGenerator().get_state();
  model::save_checkpoint(path, d);
}

void Trainer::load_checkpoint(const std::string& path) {
  model::CheckpointData d;
  d.model = model.ptr();
  if (ema) d.ema = std::dynamic_pointer_cast<model::YoloImpl>(ema->module());
  d.optimizer = optimizer.get();
  model::load_checkpoint(path, d);
  start_epoch = static_cast<int>(d.epoch);
  global_iter = d.ints.at("global_iter");
  last_opt_step = d.ints.at("last_opt_step");
  if (ema) ema->set_updates(d.ints.at("ema_updates"));
  bad_steps = static_cast<int>(d.ints.at("bad_steps"));
  best_epoch = static_cast<int>(d.ints.at("best_epoch"));
  epochs_without_improvement = static_cast<int>(d.ints.at("epochs_without_improvement"));
  best_fitness = d.doubles.at("best_fitness");
  if (d.tensors.count("rng_cpu")) at::detail::getDefaultCPUGenerator().set_state(d.tensors.at("rng_cpu"));
}

}  // namespace omnidist::engine
