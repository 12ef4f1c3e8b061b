#pragma once
// The trainer: builds model, loss, optimizer, schedule, EMA and loaders from a
// resolved config, runs the epoch loop and calls its hooks. Everything a run
// produces goes into <project>/<name>/: config.yaml, results.csv, train.log,
// last.ckpt, best.ckpt (atomic), plots.
//
//   Trainer t(Config::load("configs/experiments/quickstart.yaml"));
//   TrainSummary s = t.train();
//
// setup() runs its steps in order: open_run_folder, open_datasets,
// record_config, build_model, build_loaders, build_optimisation, restore.
// run_step() is one training step read top to bottom (docs/training.md
// "The engine").
#include <torch/torch.h>

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "omnidist/core/config.hpp"
#include "omnidist/core/run_lock.hpp"
#include "omnidist/engine/best_fitness.hpp"
#include "omnidist/engine/distributed.hpp"
#include "omnidist/engine/ema.hpp"
#include "omnidist/engine/epoch_metrics.hpp"
#include "omnidist/engine/grad_scaler.hpp"
#include "omnidist/engine/held_weights.hpp"
#include "omnidist/engine/hooks.hpp"
#include "omnidist/engine/run_inputs.hpp"
#include "omnidist/engine/schedule.hpp"
#include "omnidist/engine/train_settings.hpp"
#include "omnidist/loss/yolo_loss.hpp"
#include "omnidist/engine/low_precision_copy.hpp"
#include "omnidist/model/precision.hpp"
#include "omnidist/model/yolo.hpp"

namespace omnidist::data {
class Loader;
class Dataset;
struct Batch;
}
namespace omnidist::eval {
struct MetricsReport;
}
namespace omnidist::model {
struct Checkpoint;
}

namespace omnidist::engine {

struct TrainSummary {
  std::string run_dir, last_ckpt, best_ckpt;
  int epochs_done = 0, best_epoch = -1;
  double best_fitness = BestFitness::kNone;
  bool early_stopped = false;
  std::vector<double> final_train_losses;  ///< the last epoch's mean of each loss::LossItems term
};

/// Metrics a validation pass returns (engine/validator.hpp: the default one).
struct ValMetrics {
  std::vector<std::pair<std::string, double>> values;  ///< ordered, e.g. val/box ..., metrics/map50
  double fitness = 0;
  std::shared_ptr<const eval::MetricsReport> report;  ///< the full evaluation, when the validator made one
};

/// Where the run is: the loop's counters and this epoch's running sums. The
/// trainer moves them; hooks read them and change `accumulate`
/// (Trainer::set_accumulate) and `stop` (Trainer::request_stop) only.
struct TrainState {
  int epoch = 0;              ///< the epoch being trained (0-based)
  int start_epoch = 0;        ///< the first epoch to run; a resume continues here (last.ckpt)
  int epochs = 0, batches_per_epoch = 0;
  long global_iter = 0;       ///< optimizer-visible iteration count (ni in YOLOv7)
  long last_opt_step = -1;
  int accumulate = 1;         ///< batches per optimizer step (the schedule's)
  int bad_steps = 0;          ///< consecutive non-finite steps
  bool stop = false, early_stopped = false;
  loss::LossItems epoch_loss;  ///< running sum of this epoch's loss items
  long epoch_steps = 0, epoch_images = 0;
  double epoch_seconds = 0;
  std::vector<double> phase_seconds;  ///< this epoch, by Phase
  const data::Batch* current_batch = nullptr;  ///< the batch being trained (valid in before/after_step)
};

/// Where the run writes, on which device, among which processes.
struct RunContext {
  std::string dir;                      ///< <project>/<name>
  torch::Device device{torch::kCPU};
  DistEnv dist;                         ///< rank and world size (1 process: rank 0 of 1)
  std::shared_ptr<ProcessGroup> pg;     ///< set when world_size > 1
  bool is_main() const { return dist.rank == 0; }
};

/// What is trained and how: the model with its EMA, the optimizer, the losses
/// and the schedule.
struct TrainModules {
  model::Yolo model{nullptr};
  std::unique_ptr<ModelEma> ema;        ///< null when train.ema is off
  std::unique_ptr<torch::optim::Optimizer> optimizer;
  std::unique_ptr<loss::YoloLoss> criterion;
  std::unique_ptr<loss::YoloLoss> val_criterion;  ///< 3-positive, for the validation loss
  std::unique_ptr<Schedule> schedule;
};

/// The data the run reads.
struct TrainLoaders {
  std::unique_ptr<data::Loader> train, val;
};

/// What the run has measured: hooks put (through Trainer's record_* and
/// set_final_validation), writers read.
struct RunRecord {
  BestFitness best;     ///< best fitness so far and the patience count (saved in last.ckpt)
  ValMetrics last_val;  ///< the latest validation (of this epoch or an earlier one)
  /// After training: the final validation, best.ckpt's (report only), and what
  /// it validated ("best.ckpt, epoch 7"; "the last epoch" without a best.ckpt).
  ValMetrics final_val;
  std::string final_source;
  EpochMetrics metrics; ///< this epoch's values
};

/// Where a training step's time goes (Trainer::phase_seconds; results.csv time/*).
enum class Phase { kData, kForward, kLoss, kBackward, kStep };
inline constexpr int kPhaseCount = 5;
inline constexpr const char* kPhaseNames[kPhaseCount] = {"time/data", "time/forward", "time/loss", "time/backward",
                                                         "time/step"};

class Trainer {
 public:
  /// `resume`: continue from <run>/last.ckpt; the config must match the saved one.
  Trainer(Config cfg, bool resume = false);
  ~Trainer();
  TrainSummary train();
  void register_hook(std::shared_ptr<HookBase> h) { hooks_.push_back(std::move(h)); }
  /// Replace the validation pass (e.g. with the full evaluator).
  using ValidateFn = std::function<ValMetrics(Trainer&)>;
  void set_validator(ValidateFn fn) { validator_ = std::move(fn); }

  // What hooks see: read-only views of the run. The resolved config is
  // read-only too: hooks get their settings when they are built
  // (engine/train_settings.hpp).
  const Config& config() const { return cfg_; }
  const RunContext& run() const { return run_; }
  const TrainModules& modules() const { return modules_; }
  const TrainLoaders& loaders() const { return loaders_; }
  const TrainState& state() const { return state_; }
  const RunRecord& record() const { return record_; }
  bool is_main() const { return run_.is_main(); }

  // What a hook may change, one action each (engine/train_hooks.cpp says
  // which hook calls which).
  /// The optimizer's learning rate per parameter group and its momentum (the schedule's).
  void set_lr_momentum(const double (&lr)[kParamGroups], double momentum);
  /// Batches per optimizer step from the next step on.
  void set_accumulate(int n);
  /// A value of this epoch's metrics (results.csv, the epoch row, TensorBoard).
  void record_metric(const std::string& key, double value);
  void record_metrics(const EpochMetrics::Values& values);
  /// A text cell of this epoch's results.csv row.
  void record_text(const std::string& key, const std::string& text);
  /// This epoch's validation: the latest (record().last_val), its values and
  /// fitness put into the metrics.
  void record_validation(ValMetrics v);
  /// The best-fitness tracker updated with this epoch and the latest validation's fitness.
  void update_best_fitness();
  /// After training: the final validation and what it validated.
  void set_final_validation(ValMetrics v, std::string source);
  /// Under DDP: BatchNorm running statistics averaged over the ranks.
  void average_batchnorm();
  /// The run stops after this epoch (TrainSummary::early_stopped); `reason` is logged.
  void request_stop(const std::string& reason);

  /// Model used for validation and saving as "best": the EMA when on.
  model::Yolo eval_model();
  ValMetrics run_validation();
  void save_checkpoint(const std::string& path);
  void load_checkpoint(const std::string& path);
  /// The train.* settings, resolved at the end of setup (engine/train_settings.hpp).
  const TrainSettings& settings() const { return settings_; }
  /// The dataset, splits and device, resolved once at the start of setup (engine/run_inputs.hpp).
  const RunInputs& inputs() const { return inputs_; }
  int nc() const { return nc_; }
  double d_max() const { return d_max_; }
  const std::vector<std::string>& class_names() const { return names_; }

 private:
  struct Splits;
  // setup, in order
  void setup(bool resume);
  void open_run_folder(bool resume);
  void join_processes();
  Splits open_datasets();
  void record_config(bool resume);
  void build_model(const data::Dataset& train_ds, bool resume);
  void import_initial_weights();
  void build_loaders(const Splits& splits);
  void build_optimisation();
  void restore(const std::string& last);
  // the loop
  void train_one_epoch();
  int begin_epoch();
  /// What a step did: trained, skipped (a non-finite loss on some rank), no
  /// batch on this rank (it joined the collectives), or no rank has a batch.
  enum class StepResult { kTrained, kSkipped, kNoBatch, kEnd };
  /// What every rank learns before a step's backward (docs/distributed.md).
  struct StepVote {
    int with_batch = 0;  ///< ranks with a batch this step
    int non_finite = 0;  ///< ranks whose loss is not finite
    int signal = 0;      ///< SIGINT / SIGTERM received on some rank (0: none)
  };
  StepResult run_step(const data::Batch* batch, int i);
  StepVote vote(bool has_batch, bool finite) const;
  model::ModelOutput forward(const torch::Tensor& images);
  void optimizer_step();
  void skip_bad_step(const data::Batch* batch, int i, bool finite, int ranks_bad);
  std::string save_mid_epoch(int resume_at);
  void gather_epoch_sums();
  void restore_rank_sums(const model::Checkpoint& c, const std::string& path);
  std::string resume_command() const;
  std::string progress_text() const;
  void lap(Phase p);
  [[noreturn]] void stop_interrupted();
  TrainSummary summary() const;
  void run_epochs();
  void set_status(const std::string& status) const;

  Config cfg_;
  RunContext run_;
  TrainModules modules_;
  TrainLoaders loaders_;
  TrainState state_;
  RunRecord record_;
  std::vector<std::shared_ptr<HookBase>> hooks_;  ///< the user's until train(), then build_hooks' list
  ValidateFn validator_;
  TrainSettings settings_;
  RunInputs inputs_;
  int nc_ = 1;
  double d_max_ = 100;
  std::vector<std::string> names_;
  bool resume_ = false;
  bool channels_last_ = false;
  model::Precision precision_ = model::Precision::kFP32;  ///< train.precision, resolved
  GradScaler grad_scaler_;                                ///< fp16 only; new each epoch
  std::unique_ptr<HeldWeights> held_;  ///< train.trainable=new: what model.weights set, held; null: all train
  std::unique_ptr<LowPrecisionCopy> lp_copy_;  ///< bf16 copy of the model (train.precision_mode); new each epoch
  std::chrono::steady_clock::time_point lap_start_;
  std::unique_ptr<RunLock> run_lock_;  ///< held for the whole run (rank 0)
  int resume_batch_ = 0;               ///< mid-epoch resume: first batch of the epoch to run
  int interrupted_at_ = 0;             ///< > 0: a signal stopped the epoch before this batch
  bool created_run_dir_ = false;       ///< this run made its folder (a failed setup removes it)
  int stop_signal_ = 0;                ///< the signal the ranks agreed to stop on (0: none)
  /// Under DDP, for a mid-epoch save: every rank's running sums, one row per
  /// rank ([world, kCount + 2]: loss sums, steps, images); gather_epoch_sums fills it.
  torch::Tensor rank_sums_;
};

}  // namespace omnidist::engine
