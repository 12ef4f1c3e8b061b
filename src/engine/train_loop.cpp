// The epoch loop and one training step (Detectron2's SimpleTrainer.run_step):
// the loop calls the hooks at fixed points; everything else a run does
// (schedule, validation, checkpoints, results.csv, early stop) is a hook.
#include <spdlog/spdlog.h>

#include <signal.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "omnidist/core/error.hpp"
#include "omnidist/core/fault.hpp"
#include "omnidist/core/interrupt.hpp"
#include "omnidist/core/logging.hpp"
#include "omnidist/core/progress.hpp"
#include "omnidist/data/loader.hpp"
#include "omnidist/engine/distributed.hpp"
#include "omnidist/engine/optimizer.hpp"
#include "omnidist/engine/resume.hpp"
#include "omnidist/engine/run_outputs.hpp"
#include "omnidist/engine/train_hooks.hpp"
#include "omnidist/engine/trainer.hpp"
#include "omnidist/model/device_precision.hpp"
#include "omnidist/model/torch_compat.hpp"

namespace fs = std::filesystem;

namespace omnidist::engine {

namespace {

// BatchNorm in eval mode: running statistics frozen and used in the forward,
// so a step no longer depends on how the batch is split (the affine weights
// still train). For fine-tuning on small batches, and exact DDP checks.
void freeze_batchnorm(torch::nn::Module& m) {
  for (auto& sub : m.modules(/*include_self=*/false))
    if (dynamic_cast<torch::nn::BatchNorm2dImpl*>(sub.get())) sub->eval();
}

// The running statistics of BatchNorm layers in train mode (the only
// buffers a forward changes), as copies.
std::vector<torch::Tensor> batchnorm_state(torch::nn::Module& m, bool snapshot) {
  std::vector<torch::Tensor> out;
  for (auto& sub : m.modules(/*include_self=*/false)) {
    auto* bn = dynamic_cast<torch::nn::BatchNorm2dImpl*>(sub.get());
    if (!bn || !bn->is_training()) continue;
    for (auto* t : {&bn->running_mean, &bn->running_var, &bn->num_batches_tracked})
      if (t->defined()) out.push_back(snapshot ? t->detach().clone() : *t);
  }
  return out;
}

void restore_batchnorm_state(torch::nn::Module& m, const std::vector<torch::Tensor>& saved) {
  torch::NoGradGuard ng;
  const auto live = batchnorm_state(m, /*snapshot=*/false);
  for (size_t k = 0; k < live.size() && k < saved.size(); ++k) live[k].copy_(saved[k]);
}

}  // namespace

TrainSummary Trainer::train() {
  // A run that fails its checks in setup (dataset, model, weights) leaves no
  // run folder behind: remove it when this call created it (name2 included).
  try {
    setup(resume_);
  } catch (...) {
    if (created_run_dir_ && is_main() && !run_.dir.empty() && fs::exists(run_.dir)) {
      remove_log_files();
      run_lock_.reset();
      std::error_code ec;
      fs::remove_all(run_.dir, ec);
    }
    throw;
  }
  hooks_ = build_hooks(settings_, hooks_);
  set_status("running");
  try {
    run_epochs();
  } catch (const Interrupted&) {
    set_status("interrupted");
    throw;
  } catch (...) {
    set_status("failed");
    throw;
  }
  set_status("finished");
  remove_log_files();
  return summary();
}

void Trainer::run_epochs() {
  for (auto& h : hooks_) h->before_train(*this);
  InterruptGuard on_signal;
  for (state_.epoch = state_.start_epoch; state_.epoch < state_.epochs && !state_.stop; ++state_.epoch) {
    record_.metrics.clear();
    for (auto& h : hooks_) h->before_epoch(*this);
    train_one_epoch();
    if (interrupted_at_ > 0) stop_interrupted();
    state_.start_epoch = state_.epoch + 1;  // the epoch is trained: a checkpoint from here on resumes after it
    for (auto& h : hooks_) h->after_epoch(*this);
    set_status(stop_signal_ ? "interrupted" : "running");  // status.json counts the epochs done, as results.csv
  }
  for (auto& h : hooks_) h->after_train(*this);
}

// status.json (engine/resume.hpp): how far the run got, for `--resume`.
void Trainer::set_status(const std::string& status) const {
  if (!is_main()) return;
  try {
    // Epochs done: start_epoch while the loop runs (the first epoch not yet trained).
    write_run_status(run_.dir, status, status == "finished" ? state_.epoch : state_.start_epoch, state_.epochs);
  } catch (const std::exception& e) {  // the run itself must not fail on it
    spdlog::warn("status.json not written: {}", e.what());
  }
}

void Trainer::train_one_epoch() {
  const int first_batch = begin_epoch();
  const auto t0 = std::chrono::steady_clock::now();
  // A resumed epoch counts (and times) only the batches it trains: the skipped
  // ones took no time and would inflate the rate.
  const std::string label = "epoch " + std::to_string(state_.epoch + 1) + "/" + std::to_string(state_.epochs) +
                            (first_batch > 0 ? " from batch " + std::to_string(first_batch + 1) : "");
  ProgressBar bar(label, state_.batches_per_epoch - first_batch, "it");
  for (int i = first_batch; i < state_.batches_per_epoch; ++i) {
    lap_start_ = std::chrono::steady_clock::now();
    auto batch = loaders_.train->next();  // none: this rank's samples ran out (bad ones are left out)
    // On CUDA, page-locked host memory lets the copy overlap (non_blocking).
    if (batch && run_.device.is_cuda()) batch->images = batch->images.pin_memory();
    lap(Phase::kData);
    state_.global_iter = i + static_cast<long>(state_.batches_per_epoch) * state_.epoch;
    state_.current_batch = batch ? &*batch : nullptr;
    for (const char* fault : {"sigint", "sigterm_parent"})  // test-only (core/fault.hpp)
      fault_point(fault, "step_" + std::to_string(state_.global_iter));
    for (auto& h : hooks_) h->before_step(*this);
    const StepResult r = run_step(state_.current_batch, i);
    if (r == StepResult::kTrained) for (auto& h : hooks_) h->after_step(*this);
    state_.current_batch = nullptr;
    if (r == StepResult::kEnd) break;
    bar.update(1, r == StepResult::kTrained ? progress_text() : std::string());
    // SIGINT/SIGTERM on any rank: every rank stops at the same optimizer-step
    // boundary (accumulated gradients are not saved), so the checkpoint resumes exactly.
    if (stop_signal_ && state_.last_opt_step == state_.global_iter) {
      interrupted_at_ = i + 1;
      break;
    }
  }
  bar.finish();
  state_.epoch_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Model mode, the loader at the epoch's first batch, fresh sums (or, on a
// mid-epoch resume, those load_checkpoint restored), the fp16 loss scale.
// Returns the first batch to train.
int Trainer::begin_epoch() {
  modules_.model->train();
  if (settings_.freeze_bn) freeze_batchnorm(*modules_.model);
  if (held_) {  // train.trainable=new: the values the run holds, taken once (after a resume loaded them)
    if (!held_->captured()) held_->capture(*modules_.model);
    held_->set_modes(*modules_.model);
  }
  const int first_batch = resume_batch_;
  resume_batch_ = 0;
  loaders_.train->start_epoch(state_.epoch);
  // Batches are a function of (seed, epoch, index): skipping is exact.
  for (int k = 0; k < first_batch; ++k) loaders_.train->next();
  if (first_batch == 0) {
    state_.epoch_loss = loss::LossItems::zeros();
    state_.epoch_steps = state_.epoch_images = 0;
  }
  modules_.optimizer->zero_grad();
  // Dynamic loss scaling, fp16 only (per epoch; the scale settles in a few steps).
  grad_scaler_ = GradScaler(precision_ == model::Precision::kFP16);
  // bf16 on the CPU: forward/backward on a bf16 copy of the fp32 masters, made
  // after the modes above are set (engine/low_precision_copy.hpp).
  lp_copy_ = make_low_precision_copy(precision_, settings_.precision_mode, modules_.model, run_.device,
                                     /*announce=*/state_.epoch == state_.start_epoch);
  state_.phase_seconds.assign(kPhaseCount, 0.0);
  return first_batch;
}

// One step, top to bottom: forward, loss, the ranks' vote, backward, and
// every `accumulate` iterations the optimizer step. `batch` is null where
// this rank has none left: it still joins the vote and the gradient
// all-reduce (with zero gradients, as PyTorch's Join does), so every rank
// runs the same collectives whatever it skipped.
Trainer::StepResult Trainer::run_step(const data::Batch* batch, int i) {
  loss::LossResult r;
  // A skipped step leaves no trace: its forward already moved BatchNorm's
  // running statistics (with NaN, when the input or the weights were bad).
  const std::vector<torch::Tensor> bn_before = batchnorm_state(*modules_.model, /*snapshot=*/true);
  if (batch) {
    const model::ModelOutput out = forward(batch->images);
    lap(Phase::kForward);
    r = (*modules_.criterion)(out.levels, batch->targets.to(run_.device), out.height_logit, batch->heights.to(run_.device));
    lap(Phase::kLoss);
  }
  if (batch && fault_requested("nan_loss", "step_" + std::to_string(state_.global_iter)))  // test-only (core/fault.hpp)
    r.total = r.total * std::numeric_limits<double>::quiet_NaN();
  const bool finite = !batch || std::isfinite(r.total.item<double>());
  const StepVote v = vote(batch != nullptr, finite);
  if (v.with_batch == 0) return StepResult::kEnd;
  if (v.signal && !stop_signal_) {
    stop_signal_ = v.signal;
    // Said now: a second signal exits at once, with no chance to say it later.
    set_status("interrupted");
  }
  if (v.non_finite > 0) {  // on any rank: every rank skips this step
    restore_batchnorm_state(*modules_.model, bn_before);
    skip_bad_step(batch, i, finite, v.non_finite);
    return StepResult::kSkipped;
  }
  state_.bad_steps = 0;
  if (batch) {
    // Gradients are averaged over ranks (average_gradients), and each rank's
    // loss is × its local batch; × world size makes N ranks' step that of one
    // process on the global batch (official YOLOv7: loss *= WORLD_SIZE).
    grad_scaler_.scale(run_.pg ? r.total * static_cast<double>(run_.dist.world_size) : r.total).backward();
    if (lp_copy_) lp_copy_->accumulate_grads();  // onto the fp32 masters, before DDP averaging and clipping
  }
  lap(Phase::kBackward);
  if (state_.global_iter - state_.last_opt_step >= state_.accumulate) optimizer_step();
  lap(Phase::kStep);
  if (!batch) return StepResult::kNoBatch;
  state_.epoch_loss.add(r.items);
  ++state_.epoch_steps;
  state_.epoch_images += batch->images.size(0);
  return StepResult::kTrained;
}

// Three counts over the ranks and the signal, in one small all-reduce under
// DDP (the local values in one process).
Trainer::StepVote Trainer::vote(bool has_batch, bool finite) const {
  const int sig = interrupt_signal();
  StepVote v{has_batch ? 1 : 0, finite ? 0 : 1, sig};
  if (!run_.pg) return v;
  auto t = torch::tensor({float(v.with_batch), float(v.non_finite), sig == SIGINT ? 1.0f : 0.0f,
                          sig != 0 && sig != SIGINT ? float(sig) : 0.0f});
  run_.pg->allreduce_sum(t);
  const auto c = t.accessor<float, 1>();
  v.with_batch = static_cast<int>(c[0]);
  v.non_finite = static_cast<int>(c[1]);
  // Any other signal (SIGTERM) outranks SIGINT; all ranks then exit with the same code.
  v.signal = c[3] > 0 ? (sig != 0 && sig != SIGINT ? sig : SIGTERM) : (c[2] > 0 ? SIGINT : 0);
  return v;
}

// bf16/fp16: the forward runs on the low-precision copy, or through autocast
// on the fp32 weights; the loss runs in fp32 (the head casts its outputs).
model::ModelOutput Trainer::forward(const torch::Tensor& images) {
  model::compat::AutocastGuard amp(precision_ != model::Precision::kFP32 && !lp_copy_, run_.device.type(),
                                   model::to_dtype(precision_));
  auto x = images.to(run_.device, /*non_blocking=*/true);
  if (lp_copy_) lp_copy_->sync_weights();
  model::Yolo& net = lp_copy_ ? lp_copy_->working() : modules_.model;
  return net->forward(channels_last_ ? model::compat::to_channels_last(x) : x);
}

void Trainer::optimizer_step() {
  if (run_.pg) average_gradients(*run_.pg, *modules_.model);
  const bool grads_ok = grad_scaler_.unscale(modules_.model->parameters());  // fp16: inf/NaN → skip, scale backs off
  if (grads_ok) {
    if (const double clip = settings_.grad_clip; clip > 0)
      torch::nn::utils::clip_grad_norm_(modules_.model->parameters(), clip);
    modules_.optimizer->step();
    if (held_) held_->restore(*modules_.model);  // before the bf16 copy and the EMA read the masters
    if (lp_copy_) lp_copy_->pull_weights();
    if (modules_.ema) modules_.ema->update(*modules_.model);
    if (held_ && modules_.ema) held_->restore(*modules_.ema->module());  // exact, not d·v + (1−d)·v
  }
  grad_scaler_.update(grads_ok);
  modules_.optimizer->zero_grad();
  state_.last_opt_step = state_.global_iter;
}

// A non-finite loss on some rank: every rank skips the step and drops its
// accumulated gradients; too many in a row stop the run with last.ckpt saved
// (by rank 0). `finite`: this rank's own loss was finite.
void Trainer::skip_bad_step(const data::Batch* batch, int i, bool finite, int ranks_bad) {
  const int max_bad = settings_.max_bad_steps;
  ++state_.bad_steps;  // consecutive: a finite step resets it
  std::string files;
  for (size_t k = 0; batch && k < batch->info.size() && k < 4; ++k) files += (k ? ", " : "") + batch->info[k].path;
  if (batch && batch->info.size() > 4) files += ", ...";
  const std::string where = run_.pg ? fmt::format(" on {} of {} ranks", ranks_bad, run_.dist.world_size) : "";
  if (!finite || is_main())
    spdlog::warn("non-finite loss{} at epoch {}/{} batch {} (bad step {}/{} in a row): step skipped{}{}", where,
                 state_.epoch + 1, state_.epochs, i + 1, state_.bad_steps, max_bad, finite ? "" : "; batch: ",
                 finite ? "" : files);
  modules_.optimizer->zero_grad();
  if (state_.bad_steps > max_bad) {
    const std::string saved = save_mid_epoch(i);
    throw Error("training stopped: " + std::to_string(state_.bad_steps) + " non-finite losses (train.max_bad_steps)" + saved);
  }
}

// The mid-epoch state, saved by rank 0 after every rank's running loss sums
// were gathered (a collective: every rank calls it). Returns the log's
// "; last.ckpt saved in ..." on rank 0, "" elsewhere.
std::string Trainer::save_mid_epoch(int resume_at) {
  state_.start_epoch = state_.epoch;
  resume_batch_ = resume_at;
  gather_epoch_sums();
  std::string said;
  if (is_main()) {
    save_checkpoint(run_.dir + "/last.ckpt");
    said = "; " + run_.dir + "/last.ckpt saved";
  }
  if (run_.pg) run_.pg->barrier();  // no rank exits (and ends the launcher's wait) before the file is in place
  return said;
}

// The progress bar's running means of this epoch's loss terms.
std::string Trainer::progress_text() const {
  return loss::LossItems{state_.epoch_loss.values / static_cast<double>(state_.epoch_steps)}.text();
}

std::string Trainer::resume_command() const { return "omnidist train --resume " + run_.dir; }

void Trainer::lap(Phase p) {
  const auto now = std::chrono::steady_clock::now();
  state_.phase_seconds[static_cast<size_t>(p)] += std::chrono::duration<double>(now - lap_start_).count();
  lap_start_ = now;
}

// A signal stopped the epoch (on every rank at the same batch): save the
// mid-epoch state (resume continues at this batch with these sums) and end
// the run with the signal's exit code.
void Trainer::stop_interrupted() {
  const std::string saved = save_mid_epoch(interrupted_at_);
  const std::string what = "interrupted by signal " + std::to_string(stop_signal_) + " at epoch " +
                           std::to_string(state_.epoch + 1) + "/" + std::to_string(state_.epochs) + " batch " +
                           std::to_string(interrupted_at_);
  if (!is_main()) {
    remove_log_files();
    throw Interrupted(stop_signal_, what + " (rank " + std::to_string(run_.dist.rank) + "; rank 0 saves)");
  }
  const std::string full = what + saved + "; continue with: " + resume_command();
  spdlog::warn("{}", full);  // into train.log too, before it closes
  remove_log_files();
  throw Interrupted(stop_signal_, full);
}

TrainSummary Trainer::summary() const {
  TrainSummary s;
  s.run_dir = run_.dir;
  s.last_ckpt = run_.dir + "/last.ckpt";
  s.best_ckpt = run_.dir + "/best.ckpt";
  s.epochs_done = state_.epoch;
  s.best_epoch = record_.best.epoch();
  s.best_fitness = record_.best.fitness();
  s.early_stopped = state_.early_stopped;
  if (state_.epoch_loss.values.defined() && state_.epoch_steps > 0) {
    const loss::LossItems mean{state_.epoch_loss.values / double(state_.epoch_steps)};
    for (int64_t k = 0; k < loss::LossItems::kCount; ++k) s.final_train_losses.push_back(mean[k]);
  }
  return s;
}

void Trainer::set_lr_momentum(const double (&lr)[kParamGroups], double momentum) {
  engine::set_lr_momentum(*modules_.optimizer, lr, momentum);
}
void Trainer::set_accumulate(int n) { state_.accumulate = n; }
void Trainer::record_metric(const std::string& key, double value) { record_.metrics.put(key, value); }
void Trainer::record_metrics(const EpochMetrics::Values& values) { record_.metrics.put(values); }
void Trainer::record_text(const std::string& key, const std::string& text) { record_.metrics.put_text(key, text); }

void Trainer::record_validation(ValMetrics v) {
  record_.last_val = std::move(v);
  record_.metrics.put(record_.last_val.values);
  record_.metrics.put("fitness", record_.last_val.fitness);
}

// The validation's total loss breaks a tie of fitness (BestFitness::update).
void Trainer::update_best_fitness() {
  double val_loss = std::numeric_limits<double>::quiet_NaN();
  for (const auto& [name, v] : record_.last_val.values)
    if (name == "val/total") val_loss = v;
  record_.best.update(state_.epoch, record_.last_val.fitness, val_loss);
}

void Trainer::set_final_validation(ValMetrics v, std::string source) {
  record_.final_val = std::move(v);
  record_.final_source = std::move(source);
}

void Trainer::average_batchnorm() {
  if (run_.pg) average_bn_stats(*run_.pg, *modules_.model);
}

void Trainer::request_stop(const std::string& reason) {
  if (!reason.empty()) spdlog::info("{}", reason);
  state_.stop = state_.early_stopped = true;
}

ValMetrics Trainer::run_validation() {
  OD_CHECK(validator_, "Trainer: no validator (set_validator was given an empty function)");
  return validator_(*this);
}

}  // namespace omnidist::engine
