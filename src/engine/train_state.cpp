// Trainer checkpoints: everything needed to continue bit-for-bit at an epoch
// boundary — model, EMA (and its update count), optimizer state, schedule
// position, the best-fitness tracker and the torch RNG state. The
// loader needs no state: its order and augmentation are a function of
// (seed, epoch, index).
#include <ATen/CPUGeneratorImpl.h>
#include <spdlog/spdlog.h>

#include "omnidist/core/error.hpp"
#include "omnidist/engine/run_checkpoint.hpp"
#include "omnidist/engine/trainer.hpp"
#include "omnidist/model/checkpoint.hpp"

namespace omnidist::engine {

namespace {
double scalar(const model::Checkpoint& c, const std::string& key, const std::string& path) {
  auto it = c.scalars.find(key);
  if (it == c.scalars.end()) throw InputError(path, 0, "checkpoint lacks trainer state '" + key + "' (not a training checkpoint?)");
  return it->second;
}
}  // namespace

// Every rank's running sums in one tensor, row = rank (all ranks call it).
void Trainer::gather_epoch_sums() {
  rank_sums_ = torch::Tensor();
  if (!run_.pg) return;
  const int64_t k = loss::LossItems::kCount;
  auto all = torch::zeros({run_.dist.world_size, k + 2}, torch::kDouble);
  all[run_.dist.rank].slice(0, 0, k).copy_(state_.epoch_loss.values.detach().cpu().to(torch::kDouble));
  all[run_.dist.rank][k] = static_cast<double>(state_.epoch_steps);
  all[run_.dist.rank][k + 1] = static_cast<double>(state_.epoch_images);
  run_.pg->allreduce_sum(all);
  rank_sums_ = all;
}

// A mid-epoch checkpoint saved under DDP: this rank's own row. A checkpoint
// from another world size cannot be split by rank: rank 0 keeps the saved
// sums, the others start this epoch's sums afresh (results.csv's train loss
// for that one epoch is then approximate; the weights are not affected).
void Trainer::restore_rank_sums(const model::Checkpoint& c, const std::string& path) {
  auto it = c.tensors.find("epoch_sums_per_rank");
  if (it == c.tensors.end() && !run_.pg) return;
  const int64_t k = loss::LossItems::kCount;
  if (it != c.tensors.end() && it->second.dim() == 2 && it->second.size(0) == run_.dist.world_size &&
      it->second.size(1) == k + 2) {
    const auto row = it->second[run_.dist.rank];
    state_.epoch_loss = loss::LossItems{row.slice(0, 0, k).to(torch::kFloat).clone()};
    state_.epoch_steps = static_cast<long>(row[k].item<double>());
    state_.epoch_images = static_cast<long>(row[k + 1].item<double>());
    return;
  }
  spdlog::warn("{}: saved mid-epoch by another number of processes: this epoch's train-loss means restart on rank {}",
               path, run_.dist.rank);
  if (run_.dist.rank != 0) {
    state_.epoch_loss = loss::LossItems::zeros();
    state_.epoch_steps = state_.epoch_images = 0;
  }
}

void Trainer::save_checkpoint(const std::string& path) {
  spdlog::info("saving {}", path);  // a large model takes seconds: say why the terminal waits
  model::Checkpoint c;
  c.model = model::state_dict(*modules_.model);
  if (modules_.ema) c.ema = model::state_dict(*modules_.ema->module());
  c.optimizer = model::serialize_optimizer(*modules_.optimizer);
  c.epoch = state_.start_epoch;
  c.config_yaml = cfg_.dump();
  c.scalars["global_iter"] = static_cast<double>(state_.global_iter);
  c.scalars["last_opt_step"] = static_cast<double>(state_.last_opt_step);
  c.scalars["ema_updates"] = modules_.ema ? static_cast<double>(modules_.ema->updates()) : 0.0;
  c.scalars["bad_steps"] = state_.bad_steps;
  record_.best.save(c);
  c.tensors["rng_cpu"] = at::detail::getDefaultCPUGenerator().get_state();
  add_run_info(c, inputs_.dataset, names_, /*training=*/true);
  if (held_) held_->save(c);
  // > 0 only for the mid-epoch save after SIGINT/SIGTERM: the epoch continues
  // at this batch with its running sums.
  c.scalars["epoch_batch"] = resume_batch_;
  if (resume_batch_ > 0) {
    c.tensors["epoch_loss_sum"] = state_.epoch_loss.values.detach().cpu().clone();
    c.scalars["epoch_steps"] = static_cast<double>(state_.epoch_steps);
    c.scalars["epoch_images"] = static_cast<double>(state_.epoch_images);
    // Under DDP each rank resumes its own sums (results.csv averages the ranks' means).
    if (rank_sums_.defined()) c.tensors["epoch_sums_per_rank"] = rank_sums_.clone();
  }
  model::save_checkpoint(path, c);
}

void Trainer::load_checkpoint(const std::string& path) {
  auto c = model::load_checkpoint(path);
  model::load_model_state(*modules_.model, c, /*use_ema=*/false);  // strict: refuses another architecture
  if (modules_.ema) {
    if (c.ema.empty()) throw InputError(path, 0, "checkpoint has no EMA state but train.ema is on");
    model::load_state_dict(*modules_.ema->module(), c.ema);
    modules_.ema->set_updates(static_cast<long>(scalar(c, "ema_updates", path)));
  }
  if (!c.optimizer.empty()) model::deserialize_optimizer(*modules_.optimizer, c.optimizer);
  held_ = HeldWeights::from_checkpoint(c);  // what train.trainable resolved to when the run began
  cfg_.set("train.trainable", YAML::Node(std::string(held_ ? "new" : "all")));
  state_.start_epoch = static_cast<int>(c.epoch);
  state_.global_iter = static_cast<long>(scalar(c, "global_iter", path));
  state_.last_opt_step = static_cast<long>(scalar(c, "last_opt_step", path));
  state_.bad_steps = static_cast<int>(scalar(c, "bad_steps", path));
  record_.best.load(c);
  resume_batch_ = c.scalars.count("epoch_batch") ? static_cast<int>(c.scalars.at("epoch_batch")) : 0;
  if (resume_batch_ > 0) {
    if (!c.tensors.count("epoch_loss_sum")) throw InputError(path, 0, "mid-epoch checkpoint lacks epoch_loss_sum");
    state_.epoch_loss = loss::LossItems{c.tensors.at("epoch_loss_sum").clone()};
    state_.epoch_steps = static_cast<long>(scalar(c, "epoch_steps", path));
    state_.epoch_images = static_cast<long>(scalar(c, "epoch_images", path));
    restore_rank_sums(c, path);
  }
  if (c.tensors.count("rng_cpu")) {
    auto gen = at::detail::getDefaultCPUGenerator();
    gen.set_state(c.tensors.at("rng_cpu"));
  }
}

}  // namespace omnidist::engine
