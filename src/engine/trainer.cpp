#include "omnidist/engine/trainer.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/fault.hpp"
#include "omnidist/core/interrupt.hpp"
#include "omnidist/core/logging.hpp"
#include "omnidist/core/progress.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/core/run_lock.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/loader.hpp"
#include "omnidist/engine/evaluator.hpp"
#include "omnidist/engine/grad_scaler.hpp"
#include "omnidist/engine/low_precision_copy.hpp"
#include "omnidist/engine/geo_prior_setup.hpp"
#include "omnidist/engine/optimizer.hpp"
#include "omnidist/engine/run_outputs.hpp"
#include "omnidist/engine/run_checkpoint.hpp"
#include "omnidist/engine/train_hooks.hpp"
#include "run_state.hpp"
#include "omnidist/loss/loss_weights.hpp"
#include "omnidist/model/device_precision.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "omnidist/model/weights_import.hpp"

namespace fs = std::filesystem;

namespace omnidist::engine {

model::YoloOptions model_options_from_config(const Config& cfg, int nc, double d_max) {
  return model::YoloOptions(cfg.get<std::string>("model.cfg"))
      .nc(nc)
      .distance(cfg.get<bool>("model.distance"))
      .camera_height(cfg.get<bool>("model.camera_height"))
      .d_max(d_max)
      .dist_norm(cfg.get<std::string>("model.dist_norm"))
      .h_max(cfg.get<double>("model.h_max"))
      .distance_head(cfg.get<std::string>("model.distance_head"))
      .prior_log_range(cfg.get<double>("model.prior_log_range"))
      .prior_height(cfg.get<std::string>("model.prior_height"));
}

namespace {

data::LoaderOptions loader_options(const Config& cfg, bool train, int stride, const DistEnv& dist) {
  data::LoaderOptions o;
  o.imgsz = cfg.get<int>("data.imgsz");
  // train.batch is the global batch; each rank takes its share (as YOLOv7).
  o.batch = train ? cfg.get<int>("train.batch") / dist.world_size : cfg.get<int>("eval.batch");
  if (train) {
    o.rank = dist.rank;
    o.world_size = dist.world_size;
  }
  o.workers = cfg.get<int>("data.workers");
  o.prefetch = cfg.get<int>("data.prefetch");
  o.shuffle = train;
  o.seed = cfg.get<uint64_t>("seed");
  o.cache = cfg.get<bool>("data.cache");
  o.augment = train ? data::TransformOptions::from_config(cfg) : data::TransformOptions::none();
  o.stride = stride;
  o.drop_last = false;
  return o;
}

// BatchNorm in eval mode: running statistics frozen and used in the forward,
// so a step no longer depends on how the batch is split (the affine weights
// still train). For fine-tuning on small batches, and exact DDP checks.
void freeze_batchnorm(torch::nn::Module& m) {
  for (auto& sub : m.modules(/*include_self=*/false))
    if (dynamic_cast<torch::nn::BatchNorm2dImpl*>(sub.get())) sub->eval();
}

}  // namespace

// Removes temporary files of interrupted writes (defined below).
void remove_stale_temp_files(const std::string& dir);

// The full evaluator (mAP, P/R, distance errors) validates by default.
Trainer::Trainer(Config c, bool resume) : cfg(std::move(c)), validator_(metrics_validator()), resume_(resume) {}
Trainer::~Trainer() { drop_run_state(*this); }

model::Yolo Trainer::eval_model() {
  if (ema) return model::Yolo(std::dynamic_pointer_cast<model::YoloImpl>(ema->module()));
  return model;
}

void Trainer::setup(bool resume) {
  {  // name2, name3 ... when the folder is taken (train.exist_ok reuses it). Under DDP every
     // rank must agree on the folder, so the numbering is left to single-process runs.
    std::string name = cfg.get<std::string>("name");
    const bool ddp = DistEnv::from_env().enabled();
    run_dir = resolve_run_dir(cfg.get<std::string>("project"), name, cfg.get<bool>("train.exist_ok") || ddp, resume);
    if (name != cfg.get<std::string>("name")) {
      spdlog::info("{}/{} is taken: this run goes to {}", cfg.get<std::string>("project"), cfg.get<std::string>("name"), run_dir);
      cfg.set("name", YAML::Node(name));
    }
  }
  const std::string last = run_dir + "/last.ckpt";
  // One training per run folder: the lock comes before any check or write, so
  // a second run (or a --resume while the first still runs) is refused.
  if (DistEnv::from_env().rank == 0) {
    run_state(*this).lock = std::make_unique<RunLock>(run_dir);
    remove_stale_temp_files(run_dir);
  }
  if (resume) {
    if (!fs::exists(last)) throw InputError(last, 0, "--resume: no checkpoint to resume from");
  } else if (fs::exists(last)) {
    throw InputError(run_dir, 0, "run folder already holds a checkpoint; pass --resume or choose another name=...");
  }
  dist = DistEnv::from_env();
  if (dist.enabled()) {
    const int batch = cfg.get<int>("train.batch");
    if (batch % dist.world_size)
      throw ConfigError("train.batch", "global batch " + std::to_string(batch) + " is not divisible by the " +
                                           std::to_string(dist.world_size) + " processes");
    pg = ProcessGroup::create(dist, cfg.get<std::string>("distributed.backend"),
                              std::chrono::seconds(cfg.get<int>("distributed.timeout_s")));
    spdlog::info("rank {}/{} joined ({} backend)", dist.rank, dist.world_size, pg->backend());
  }
  if (is_main()) {  // only rank 0 writes the run folder
    make_dirs(run_dir);
    add_log_file(run_dir + "/train.log");
  }
  seed_everything(cfg.get<uint64_t>("seed"));
  device = device_from_string(cfg.get<std::string>("device"));
  if (device.is_cuda() && dist.enabled()) device = torch::Device(torch::kCUDA, dist.local_rank);

  absolutize_paths(cfg, {""});  // config.yaml and checkpoints then work from any folder
  const std::string ds_path = cfg.get<std::string>("data.dataset");
  if (ds_path.empty()) throw ConfigError("data.dataset", "no dataset given (data.dataset=path/to/dataset.yaml)");
  auto train_ds = data::Dataset::open(ds_path, cfg.get<std::string>("data.train_split"));
  auto val_ds = data::Dataset::open(ds_path, cfg.get<std::string>("data.val_split"));
  if (int mi = cfg.get<int>("data.max_images"); mi > 0) {  // smoke runs: the first N of each split
    train_ds.truncate(static_cast<size_t>(mi));
    val_ds.truncate(static_cast<size_t>(mi));
  }
  // An empty split would "train" nothing and save an untrained best.ckpt.
  for (auto* ds : {&train_ds, &val_ds})
    if (ds->size() == 0)
      throw InputError(train_ds.config().split_path(ds->split()), 0,
                       "split '" + ds->split() + "' has no images (data." + (ds == &train_ds ? "train" : "val") +
                           "_split); nothing to train or validate on");
  names_ = train_ds.config().names;
  nc_ = cfg.get<int>("model.nc") > 0 ? cfg.get<int>("model.nc") : static_cast<int>(names_.size());
  OD_CHECK(nc_ > 0, "dataset ", ds_path, " has no class names");
  d_max_ = cfg.get<double>("model.d_max") > 0 ? cfg.get<double>("model.d_max") : train_ds.config().d_max;
  // Record the resolved values so that eval/detect rebuild the same model.
  cfg.set("model.nc", YAML::Node(nc_));
  cfg.set("model.d_max", YAML::Node(d_max_));
  if (resume) {
    Config saved = Config::from_string(read_file(run_dir + "/config.yaml"), run_dir + "/config.yaml");
    absolutize_paths(saved, {""});  // runs saved before paths were stored absolute
    // Only the length of the run and machine settings may change on resume.
    auto d = Config::diff(saved, cfg, {"train.epochs", "threads", "log_level", "data.workers", "train.patience",
                                          "distributed.nproc"});
    if (!d.empty()) {
      std::string keys;
      for (auto& k : d) keys += (keys.empty() ? "" : ", ") + k;
      throw ConfigError(d.front(), "--resume: config differs from the run's saved config.yaml in: " + keys);
    }
  }
  if (!resume && is_main()) write_file_atomic(run_dir + "/config.yaml", cfg.dump());

  model = model::Yolo(model_options_from_config(cfg, nc_, d_max_));
  set_geo_prior_from_dataset(*model, train_ds);
  const std::string init = cfg.get<std::string>("model.weights");
  if (!init.empty() && !resume) {
    auto rep = model::import_weights(*model, init);
    // Missing tensors would train from init unnoticed (yolov7-tiny weights
    // into yolov7): an error unless asked for.
    if (!rep.missing.empty() && !cfg.get<bool>("model.weights_partial"))
      throw ConfigError("model.weights", init + ": " + std::to_string(rep.missing.size()) +
                                             " model tensors are not in the file (another architecture?); set "
                                             "model.weights_partial=true to train with them at init. " +
                                             rep.summary());
    if (rep.complete() && rep.class_count_change.empty())
      spdlog::info("initialised from {}: {}", init, rep.summary());
    else
      spdlog::warn("initialised PARTIALLY from {}: {}", init, rep.summary());
  }
  model->to(device);
  channels_last_ = cfg.get<bool>("train.channels_last");
  if (channels_last_) model::compat::module_to_channels_last(*model);
  // The resolved precision replaces `auto` in the live config (config.yaml
  // on disk keeps what was asked for, so --resume compares like with like).
  const auto precision = model::choose_precision(cfg.get<std::string>("train.precision"), device, "train");
  cfg.set("train.precision", YAML::Node(std::string(model::precision_name(precision))));

  const int max_stride = static_cast<int>(model->strides().back());
  const int imgsz = cfg.get<int>("data.imgsz");
  if (imgsz % max_stride) throw ConfigError("data.imgsz", "must be a multiple of the largest stride " + std::to_string(max_stride));
  train_loader = std::make_unique<data::Loader>(train_ds, loader_options(cfg, true, max_stride, dist));
  val_loader = std::make_unique<data::Loader>(val_ds, loader_options(cfg, false, max_stride, dist));
  batches_per_epoch = static_cast<int>(train_loader->batches_per_epoch());
  if (int mi = cfg.get<int>("train.max_iters"); mi > 0) batches_per_epoch = std::min(batches_per_epoch, mi);

  epochs = cfg.get<int>("train.epochs");
  ScheduleOptions so;
  so.lr0 = cfg.get<double>("hyp.lr0");
  so.lrf = cfg.get<double>("hyp.lrf");
  so.momentum = cfg.get<double>("hyp.momentum");
  so.warmup_epochs = cfg.get<double>("hyp.warmup_epochs");
  so.warmup_min_iters = cfg.get<int>("hyp.warmup_min_iters");
  so.warmup_momentum = cfg.get<double>("hyp.warmup_momentum");
  so.warmup_bias_lr = cfg.get<double>("hyp.warmup_bias_lr");
  so.epochs = epochs;
  so.kind = cfg.get<std::string>("train.scheduler");
  so.batch = cfg.get<int>("train.batch");
  so.nbs = cfg.get<int>("train.nbs");
  schedule = std::make_unique<Schedule>(so, batches_per_epoch);
  accumulate = schedule->accumulate();

  OptimizerOptions oo;
  oo.kind = cfg.get<std::string>("train.optimizer");
  oo.lr0 = so.lr0;
  oo.momentum = so.momentum;
  oo.weight_decay = cfg.get<double>("hyp.weight_decay") * so.batch * accumulate / so.nbs;
  optimizer = make_optimizer(*model, oo);

  if (cfg.get<bool>("train.ema"))
    ema = std::make_unique<ModelEma>(model->clone(), cfg.get<double>("train.ema_decay"), cfg.get<double>("train.ema_tau"));

  loss::YoloLossOptions lo;
  lo.weights = loss::resolve_weights(loss::weight_inputs_from_config(cfg, nc_, model->nl(), imgsz));
  lo.nc = nc_;
  lo.ota = cfg.get<int>("hyp.loss_ota") != 0;
  lo.anchor_t = cfg.get<double>("hyp.anchor_t");
  lo.cls_pw = cfg.get<double>("hyp.cls_pw");
  lo.obj_pw = cfg.get<double>("hyp.obj_pw");
  lo.fl_gamma = cfg.get<double>("hyp.fl_gamma");
  lo.label_smoothing = cfg.get<double>("hyp.label_smoothing");
  lo.gr = cfg.get<double>("hyp.gr");
  lo.distance = model->num_extras() > 0;
  lo.d_max = d_max_;
  lo.dist_norm = cfg.get<std::string>("model.dist_norm");
  lo.camera_height = cfg.get<bool>("model.camera_height");
  lo.h_max = cfg.get<double>("model.h_max");
  criterion = std::make_unique<loss::YoloLoss>(lo, model->anchors(), model->strides());
  // The validation loss uses 3-positive assignment whatever the training one,
  // as official test.py (ComputeLoss): comparable across assignments.
  auto vo = lo;
  vo.ota = false;
  val_criterion = std::make_unique<loss::YoloLoss>(vo, model->anchors(), model->strides());
  spdlog::info("loss gains: box {:.4f} obj {:.4f} cls {:.4f} dist {:.4f} height {:.4f}", lo.weights.box,
               lo.weights.obj, lo.weights.cls, lo.weights.dist, lo.weights.height);

  if (resume) {
    load_checkpoint(last);
    spdlog::info("resumed {} at epoch {}/{}", last, start_epoch, epochs);
  }
  if (pg) {  // every rank starts from rank 0's weights (and EMA)
    broadcast_module(*pg, *model);
    if (ema) broadcast_module(*pg, *ema->module());
  }
  spdlog::info("model {}: {} parameters, {} classes, d_max {} m; {} train / {} val images, {} batches/epoch",
               cfg.get<std::string>("model.cfg"), model->num_parameters(), nc_, d_max_, train_ds.size(),
               val_ds.size(), batches_per_epoch);
}

namespace {
std::mutex g_run_state_mu;
std::map<const Trainer*, std::unique_ptr<RunState>> g_run_state;
}  // namespace

RunState& run_state(const Trainer& t) {
  std::lock_guard<std::mutex> lk(g_run_state_mu);
  auto& p = g_run_state[&t];
  if (!p) p = std::make_unique<RunState>();
  return *p;
}

void drop_run_state(const Trainer& t) {
  std::lock_guard<std::mutex> lk(g_run_state_mu);
  g_run_state.erase(&t);
}

void remove_stale_temp_files(const std::string& dir) {
  // Left by a kill during an atomic write (<file>.tmp.<pid>, or .tmp of older
  // versions). Only called under the run lock: no live writer owns them.
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    const auto p = n.rfind(".tmp");
    if (p == std::string::npos || p == 0) continue;
    const std::string tail = n.substr(p + 4);
    const bool ours = tail.empty() || (tail[0] == '.' && tail.size() > 1 &&
                                       tail.find_first_not_of("0123456789", 1) == std::string::npos);
    if (!ours || !e.is_regular_file(ec)) continue;
    spdlog::info("removing {} (left by an interrupted write)", e.path().string());
    fs::remove(e.path(), ec);
  }
}

ValMetrics Trainer::run_validation() { return validator_ ? validator_(*this) : validate_loss(); }

ValMetrics Trainer::validate_loss() {
  auto m = eval_model();
  const bool was_training = m->is_training();
  m->eval();
  torch::NoGradGuard ng;
  auto sum = torch::zeros({5});
  long n = 0;
  val_loader->start_epoch(0);
  while (auto b = val_loader->next()) {
    auto out = m->forward(b->images.to(device));
    auto r = (*val_criterion)(out.levels, b->targets.to(device), out.height_logit, b->heights.to(device));
    sum += r.items.cpu();
    ++n;
  }
  m->train(was_training);
  ValMetrics v;
  double total = 0;
  for (int k = 0; k < 5; ++k) {
    double x = n ? sum[k].item<double>() / n : 0.0;
    total += x;
    v.values.emplace_back("val/" + loss::LossResult::names()[k], x);
  }
  v.values.emplace_back("val/total", total);
  v.fitness = -total;  // without detection metrics: lower validation loss is better
  return v;
}

void Trainer::train_one_epoch() {
  model->train();
  if (cfg.get<bool>("train.freeze_bn")) freeze_batchnorm(*model);
  // A mid-epoch resume (after SIGINT) continues at run_state().resume_batch with the
  // epoch's running sums restored by load_checkpoint.
  const int first_batch = run_state(*this).resume_batch;
  run_state(*this).resume_batch = 0;
  train_loader->start_epoch(epoch);
  // Batches are a function of (seed, epoch, index): skipping is exact.
  for (int k = 0; k < first_batch; ++k) train_loader->next();
  if (first_batch == 0) {
    epoch_loss_sum = torch::zeros({5});
    epoch_steps = epoch_images = 0;
  }
  const auto t0 = std::chrono::steady_clock::now();
  ProgressBar bar("epoch " + std::to_string(epoch + 1) + "/" + std::to_string(epochs), batches_per_epoch, "it");
  optimizer->zero_grad();
  const int max_bad = cfg.get<int>("train.max_bad_steps");
  const auto precision = model::parse_precision(cfg.get<std::string>("train.precision"));  // resolved in setup
  const bool low_precision = precision != model::Precision::kFP32;
  // bf16 on the CPU: forward/backward on a bf16 copy of the fp32 masters (engine/low_precision_copy.hpp).
  auto lp_copy = make_low_precision_copy(cfg, model, device, /*announce=*/epoch == start_epoch);
  model::Yolo net = lp_copy ? lp_copy->working() : model;
  // fp16 only: dynamic loss scaling (per epoch; the scale settles in a few steps).
  GradScaler grad_scaler(precision == model::Precision::kFP16);
  const double clip = cfg.get<double>("train.grad_clip");
  // Where the time goes (seconds this epoch): data wait, forward, loss, backward, step.
  phase_seconds.assign(5, 0.0);
  auto tick = std::chrono::steady_clock::now();
  auto lap = [&](int k) {
    auto now = std::chrono::steady_clock::now();
    phase_seconds[k] += std::chrono::duration<double>(now - tick).count();
    tick = now;
  };
  if (first_batch > 0) bar.update(first_batch);
  for (int i = first_batch; i < batches_per_epoch; ++i) {
    tick = std::chrono::steady_clock::now();
    auto batch = train_loader->next();
    if (!batch) break;
    // On CUDA, page-locked host memory lets the copy overlap (non_blocking).
    if (device.is_cuda()) batch->images = batch->images.pin_memory();
    lap(0);
    global_iter = i + static_cast<long>(batches_per_epoch) * epoch;
    current_batch = &*batch;
    fault_point("sigint", "step_" + std::to_string(global_iter));  // test-only (core/fault.hpp)
    for (auto& h : hooks_) h->before_step(*this);
    model::ModelOutput out;
    {  // bf16/fp16: on the copy, or through autocast on the fp32 weights; the loss runs in fp32
      model::compat::AutocastGuard amp(low_precision && !lp_copy, device.type(), model::to_dtype(precision));
      auto x = batch->images.to(device, /*non_blocking=*/true);
      out = net->forward(channels_last_ ? model::compat::to_channels_last(x) : x);
    }
    lap(1);
    auto r = (*criterion)(out.levels, batch->targets.to(device), out.height_logit, batch->heights.to(device));
    lap(2);
    if (!std::isfinite(r.total.item<double>())) {
      ++bad_steps;  // consecutive: a finite step resets it
      std::string files;
      for (size_t k = 0; k < batch->info.size() && k < 4; ++k) files += (k ? ", " : "") + batch->info[k].path;
      if (batch->info.size() > 4) files += ", ...";
      spdlog::warn("non-finite loss at epoch {} iteration {} (bad step {}/{} in a row): step skipped; batch: {}", epoch,
                   i, bad_steps, max_bad, files);
      optimizer->zero_grad();
      if (bad_steps > max_bad) {
        save_checkpoint(run_dir + "/last.ckpt");
        throw Error("training stopped: " + std::to_string(bad_steps) +
                    " non-finite losses (train.max_bad_steps); last.ckpt saved in " + run_dir);
      }
      bar.update(1);
      current_batch = nullptr;
      continue;
    }
    bad_steps = 0;
    // Gradients are averaged over ranks (average_gradients), and each rank's
    // loss is × its local batch; × world size makes N ranks' step that of one
    // process on the global batch (official YOLOv7: loss *= WORLD_SIZE).
    grad_scaler.scale(pg ? r.total * static_cast<double>(dist.world_size) : r.total).backward();
    if (lp_copy) lp_copy->accumulate_grads();  // onto the fp32 masters, before DDP averaging and clipping
    lap(3);
    if (global_iter - last_opt_step >= accumulate) {
      if (pg) average_gradients(*pg, *model);
      const bool grads_ok = grad_scaler.unscale(model->parameters());  // fp16: inf/NaN → skip, scale backs off
      if (grads_ok) {
        if (clip > 0) torch::nn::utils::clip_grad_norm_(model->parameters(), clip);
        optimizer->step();
        if (lp_copy) lp_copy->pull_weights();
        if (ema) ema->update(*model);
      }
      grad_scaler.update(grads_ok);
      optimizer->zero_grad();
      last_opt_step = global_iter;
    }
    lap(4);
    epoch_loss_sum += r.items.cpu();
    ++epoch_steps;
    epoch_images += batch->images.size(0);
    for (auto& h : hooks_) h->after_step(*this);
    current_batch = nullptr;
    auto mean = epoch_loss_sum / static_cast<double>(epoch_steps);
    char buf[160];
    std::snprintf(buf, sizeof buf, "box %.4f obj %.4f cls %.4f dist %.4f h %.4f", mean[0].item<double>(),
                  mean[1].item<double>(), mean[2].item<double>(), mean[3].item<double>(), mean[4].item<double>());
    bar.update(1, buf);
    // SIGINT/SIGTERM: stop at the next optimizer-step boundary (accumulated
    // gradients are not saved), so the checkpoint resumes exactly.
    if (interrupt_signal() && last_opt_step == global_iter) {
      run_state(*this).interrupted_at = i + 1;
      break;
    }
  }
  bar.finish();
  epoch_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

TrainSummary Trainer::train() {
  // A run that fails its checks in setup (dataset, model, weights) leaves no
  // run folder behind: remove it when this call created it.
  const fs::path planned = fs::path(cfg.get<std::string>("project")) / cfg.get<std::string>("name");
  const bool existed = fs::exists(planned);
  try {
    setup(resume_);
  } catch (...) {
    if (!existed && is_main() && fs::exists(planned)) {
      remove_log_files();
      std::error_code ec;
      fs::remove_all(planned, ec);
    }
    throw;
  }
  add_default_hooks(*this, hooks_);
  add_output_hooks(*this, hooks_);
  for (auto& h : hooks_) h->before_train(*this);
  InterruptGuard on_signal;
  for (epoch = start_epoch; epoch < epochs && !stop; ++epoch) {
    for (auto& h : hooks_) h->before_epoch(*this);
    train_one_epoch();
    if (const int at = run_state(*this).interrupted_at; at > 0) {
      // Mid-epoch state: resume continues at this batch with these sums.
      start_epoch = epoch;
      run_state(*this).resume_batch = at;
      if (is_main()) save_checkpoint(run_dir + "/last.ckpt");
      remove_log_files();
      throw Error("interrupted by signal " + std::to_string(interrupt_signal()) + " at epoch " +
                  std::to_string(epoch + 1) + " iteration " + std::to_string(at) + ": " + run_dir +
                  "/last.ckpt saved; continue with --resume");
    }
    for (auto& h : hooks_) h->after_epoch(*this);
  }
  for (auto& h : hooks_) h->after_train(*this);
  remove_log_files();
  TrainSummary s;
  s.run_dir = run_dir;
  s.last_ckpt = run_dir + "/last.ckpt";
  s.best_ckpt = run_dir + "/best.ckpt";
  s.epochs_done = epoch;
  s.best_epoch = best_epoch;
  s.best_fitness = best_fitness;
  s.early_stopped = early_stopped;
  if (epoch_loss_sum.defined() && epoch_steps > 0) {
    auto m = epoch_loss_sum / double(epoch_steps);
    for (int k = 0; k < 5; ++k) s.final_train_losses.push_back(m[k].item<double>());
  }
  return s;
}

}  // namespace omnidist::engine
