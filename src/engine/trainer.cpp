// Trainer construction and setup: the run folder, the processes, the data,
// the model, the loaders, the optimisation and the restore of a checkpoint,
// in that order (the RNG draws of model init depend on it).
#include "omnidist/engine/trainer.hpp"

#include <spdlog/spdlog.h>

#include <filesystem>
#include <optional>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/config_resume.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/logging.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/loader.hpp"
#include "omnidist/engine/device.hpp"
#include "omnidist/engine/geo_prior_setup.hpp"
#include "omnidist/engine/optimizer.hpp"
#include "omnidist/engine/resume.hpp"
#include "omnidist/engine/config_paths.hpp"
#include "omnidist/engine/run_inputs.hpp"
#include "omnidist/engine/run_outputs.hpp"
#include "omnidist/engine/validator.hpp"
#include "omnidist/model/device_precision.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "omnidist/model/yolo_config.hpp"
#include "omnidist/model/weights_import.hpp"

namespace fs = std::filesystem;

namespace omnidist::engine {

struct Trainer::Splits {
  data::Dataset train, val;
};

// The full evaluator (mAP, P/R, distance errors) validates by default.
Trainer::Trainer(Config c, bool resume) : cfg_(std::move(c)), validator_(metrics_validator()), resume_(resume) {}
Trainer::~Trainer() = default;

model::Yolo Trainer::eval_model() {
  if (modules_.ema) return model::Yolo(std::dynamic_pointer_cast<model::YoloImpl>(modules_.ema->module()));
  return modules_.model;
}

void Trainer::setup(bool resume) {
  absolutize_paths(cfg_, {""});  // config.yaml and checkpoints then work from any folder
  inputs_ = RunInputs::from_config(cfg_);
  open_run_folder(resume);
  join_processes();
  const Splits splits = open_datasets();
  record_config(resume);
  build_model(splits.train, resume);
  build_loaders(splits);
  build_optimisation();
  if (resume) restore(run_.dir + "/last.ckpt");
  if (run_.pg) {  // every rank starts from rank 0's weights (and EMA)
    broadcast_module(*run_.pg, *modules_.model);
    if (modules_.ema) broadcast_module(*run_.pg, *modules_.ema->module());
  }
  settings_ = TrainSettings::from_config(cfg_);  // train.precision is resolved by now
  spdlog::info("model {}: {} parameters, {} classes, d_max {} m; {} train / {} val images, {} batches/epoch",
               cfg_.get<std::string>("model.cfg"), modules_.model->num_parameters(), nc_, d_max_, splits.train.size(),
               splits.val.size(), state_.batches_per_epoch);
}

// <project>/<name> (name2, name3 ... when taken), its lock, and whether it
// holds a checkpoint as --resume expects.
void Trainer::open_run_folder(bool resume) {
  // Under DDP every rank must agree on the folder, so the numbering is left
  // to single-process runs (train.exist_ok reuses the folder).
  std::string name = cfg_.get<std::string>("name");
  const bool ddp = DistEnv::from_env().enabled();
  run_.dir = resolve_run_dir(cfg_.get<std::string>("project"), name, cfg_.get<bool>("train.exist_ok") || ddp, resume);
  if (name != cfg_.get<std::string>("name")) {
    spdlog::info("{}/{} is taken: this run goes to {}", cfg_.get<std::string>("project"), cfg_.get<std::string>("name"),
                 run_.dir);
    cfg_.set("name", YAML::Node(name));
  }
  const std::string last = run_.dir + "/last.ckpt";
  created_run_dir_ = !fs::exists(run_.dir);  // a setup that fails removes only what it made
  // One training per run folder: the lock comes before any check or write, so
  // a second run (or a --resume while the first still runs) is refused.
  if (DistEnv::from_env().rank == 0) {
    run_lock_ = std::make_unique<RunLock>(run_.dir);
    remove_stale_temp_files(run_.dir);
  }
  if (resume) {
    if (!fs::exists(last)) throw InputError(last, 0, no_checkpoint_message(run_.dir));
  } else if (fs::exists(last)) {
    throw InputError(run_.dir, 0, "run folder already holds a checkpoint; pass --resume or choose another name=...");
  }
}

// The process group (DDP), the log file, the seed and the device.
void Trainer::join_processes() {
  run_.dist = DistEnv::from_env();
  if (run_.dist.enabled()) {
    const int batch = cfg_.get<int>("train.batch");
    if (batch % run_.dist.world_size)
      throw ConfigError("train.batch", "global batch " + std::to_string(batch) + " is not divisible by the " +
                                           std::to_string(run_.dist.world_size) + " processes");
    run_.pg = ProcessGroup::create(run_.dist, cfg_.get<std::string>("distributed.backend"),
                              std::chrono::seconds(cfg_.get<int>("distributed.timeout_s")));
    spdlog::info("rank {}/{} joined ({} backend)", run_.dist.rank, run_.dist.world_size, run_.pg->backend());
  }
  if (is_main()) {  // only rank 0 writes the run folder
    make_dirs(run_.dir);
    add_log_file(run_.dir + "/train.log");
  }
  seed_everything(cfg_.get<uint64_t>("seed"));
  run_.device = inputs_.torch_device();
  if (run_.device.is_cuda() && run_.dist.enabled()) run_.device = torch::Device(torch::kCUDA, run_.dist.local_rank);
}

// The train and val splits; the class count and d_max they imply are
// recorded in the config so that eval/detect rebuild the same model.
Trainer::Splits Trainer::open_datasets() {
  const std::string& ds_path = inputs_.dataset;
  if (ds_path.empty()) throw ConfigError("data.dataset", "no dataset given (data.dataset=path/to/dataset.yaml)");
  // smoke runs (data.max_images): the first N of each split
  auto train_ds = inputs_.open_split(inputs_.train_split, "train");
  auto val_ds = inputs_.open_split(inputs_.val_split, "train");
  // An empty split would "train" nothing and save an untrained best.ckpt.
  for (auto* ds : {&train_ds, &val_ds})
    if (ds->size() == 0)
      throw InputError(train_ds.config().split_path(ds->split()), 0,
                       "split '" + ds->split() + "' has no images (data." + (ds == &train_ds ? "train" : "val") +
                           "_split); nothing to train or validate on");
  names_ = train_ds.config().names;
  nc_ = cfg_.get<int>("model.nc") > 0 ? cfg_.get<int>("model.nc") : static_cast<int>(names_.size());
  OD_CHECK(nc_ > 0, "dataset ", ds_path, " has no class names");
  d_max_ = cfg_.get<double>("model.d_max") > 0 ? cfg_.get<double>("model.d_max") : train_ds.config().d_max;
  cfg_.set("model.nc", YAML::Node(nc_));
  cfg_.set("model.d_max", YAML::Node(d_max_));
  return Splits{std::move(train_ds), std::move(val_ds)};
}

// config.yaml of a new run; on resume, the check that only the length of the
// run and machine settings changed.
void Trainer::record_config(bool resume) {
  if (!resume) {
    if (is_main()) write_file_atomic(run_.dir + "/config.yaml", cfg_.dump());
    return;
  }
  Config saved = Config::from_string(read_file(run_.dir + "/config.yaml"), run_.dir + "/config.yaml");
  absolutize_paths(saved, {""});  // runs saved before paths were stored absolute
  // project and name say where the folder was when the run started; the run
  // is this folder, wherever it lies now and however the command named it.
  std::vector<std::string> ignore = resumable_keys();
  ignore.insert(ignore.end(), {"project", "name"});
  auto d = resume_config_diff(saved, cfg_, ignore);
  if (!d.empty())
    throw ConfigError(d.front(), "--resume: the config differs from the run's: " +
                                     describe_config_difference(saved, cfg_, d, run_.dir));
}

// The architecture, its initial weights (model.weights, not on resume), the
// device, the memory layout and the training precision.
void Trainer::build_model(const data::Dataset& train_ds, bool resume) {
  modules_.model = model::Yolo(model::yolo_options_from_config(cfg_, nc_, d_max_));
  set_geo_prior_from_dataset(*modules_.model, train_ds);
  if (!resume) import_initial_weights();
  modules_.model->to(run_.device);
  channels_last_ = cfg_.get<bool>("train.channels_last");
  if (channels_last_) model::compat::module_to_channels_last(*modules_.model);
  // The resolved precision replaces `auto` in the live config (config.yaml
  // on disk keeps what was asked for, so --resume compares like with like).
  const std::string asked = cfg_.get<std::string>("train.precision");
  if (asked == "int8")
    throw ConfigError("train.precision", "int8 is an inference precision (eval, detect, bench); train in fp32 or bf16");
  precision_ = model::choose_precision(asked, run_.device, "train");
  cfg_.set("train.precision", YAML::Node(std::string(model::precision_name(precision_))));
}

void Trainer::build_loaders(const Splits& splits) {
  const int max_stride = static_cast<int>(modules_.model->strides().back());
  auto val_opt = data::LoaderOptions::from_config(cfg_, /*train=*/false);
  if (val_opt.imgsz % max_stride)
    throw ConfigError("data.imgsz", "must be a multiple of the largest stride " + std::to_string(max_stride));
  val_opt.stride = max_stride;
  auto train_opt = data::LoaderOptions::from_config(cfg_, /*train=*/true);
  // train.batch is the global batch; each rank takes its share (as YOLOv7).
  train_opt.batch /= run_.dist.world_size;
  train_opt.rank = run_.dist.rank;
  train_opt.world_size = run_.dist.world_size;
  train_opt.stride = max_stride;
  loaders_.train = std::make_unique<data::Loader>(splits.train, train_opt);
  loaders_.val = std::make_unique<data::Loader>(splits.val, val_opt);
  state_.batches_per_epoch = static_cast<int>(loaders_.train->batches_per_epoch());
  if (int mi = cfg_.get<int>("train.max_iters"); mi > 0) state_.batches_per_epoch = std::min(state_.batches_per_epoch, mi);
}

// model.weights into the fresh model, and train.trainable resolved against
// what it set (a resume takes the held elements from its checkpoint).
void Trainer::import_initial_weights() {
  const std::string init = cfg_.get<std::string>("model.weights");
  std::optional<model::ImportReport> rep;
  if (!init.empty()) {
    rep = model::import_weights(*modules_.model, init, cfg_.get<int>("model.weights_nc"));
    // Missing tensors would train from init unnoticed (yolov7-tiny weights
    // into yolov7): an error unless asked for.
    if (!rep->missing.empty() && !cfg_.get<bool>("model.weights_partial"))
      throw ConfigError("model.weights", init + ": " + std::to_string(rep->missing.size()) +
                                             " model tensors are not in the file (another architecture?); set "
                                             "model.weights_partial=true to train with them at init. " +
                                             rep->summary());
    if (rep->complete() && rep->class_count_change.empty())
      spdlog::info("initialised from {}: {}", init, rep->summary());
    else
      spdlog::warn("initialised PARTIALLY from {}: {}", init, rep->summary());
  }
  const Trainable t = resolve_trainable(cfg_.get<std::string>("train.trainable"), rep ? &*rep : nullptr);
  cfg_.set("train.trainable", YAML::Node(std::string(trainable_name(t))));
  if (t != Trainable::kNew) return;
  held_ = std::make_unique<HeldWeights>(*rep);
  spdlog::info("train.trainable=new: {}", held_->summary(*modules_.model));
}

// Schedule, optimizer, EMA and the training and validation losses.
void Trainer::build_optimisation() {
  const auto so = ScheduleOptions::from_config(cfg_);
  state_.epochs = so.epochs;
  modules_.schedule = std::make_unique<Schedule>(so, state_.batches_per_epoch);
  state_.accumulate = modules_.schedule->accumulate();
  modules_.optimizer = make_optimizer(*modules_.model, OptimizerOptions::from_config(cfg_, *modules_.schedule));
  if (cfg_.get<bool>("train.ema"))
    modules_.ema = std::make_unique<ModelEma>(modules_.model->clone(), cfg_.get<double>("train.ema_decay"), cfg_.get<double>("train.ema_tau"));

  const auto lo = loss::YoloLossOptions::from_config(cfg_, modules_.model->options(), modules_.model->nl(), loaders_.train->options().imgsz);
  modules_.criterion = std::make_unique<loss::YoloLoss>(lo, modules_.model->anchors(), modules_.model->strides());
  // The validation loss uses 3-positive assignment whatever the training one,
  // as official test.py (ComputeLoss): comparable across assignments.
  auto vo = lo;
  vo.ota = false;
  modules_.val_criterion = std::make_unique<loss::YoloLoss>(vo, modules_.model->anchors(), modules_.model->strides());
  spdlog::info("loss gains: {}", loss::LossItems::text(lo.weights.per_term()));
}

void Trainer::restore(const std::string& last) {
  load_checkpoint(last);
  // Epochs count from 1 here as on the terminal; a mid-epoch checkpoint continues inside its epoch.
  spdlog::info("resumed {}: {} epoch(s) done, continuing with epoch {}/{}{}", last, state_.start_epoch,
               state_.start_epoch + 1, state_.epochs,
               resume_batch_ > 0 ? " at batch " + std::to_string(resume_batch_ + 1) : std::string());
}

}  // namespace omnidist::engine
