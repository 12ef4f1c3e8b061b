#pragma once
// The trainer: builds model, loss, optimizer, schedule, EMA and loaders from a
// resolved config, runs the epoch loop and calls its hooks. Everything a run
// produces goes into <project>/<name>/: config.yaml, results.csv, train.log,
// last.ckpt, best.ckpt (atomic), plots.
//
//   Trainer t(Config::load("configs/experiments/quickstart.yaml"));
//   TrainSummary s = t.train();
#include <torch/torch.h>

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "omnidist/core/config.hpp"
#include "omnidist/engine/distributed.hpp"
#include "omnidist/engine/ema.hpp"
#include "omnidist/engine/hooks.hpp"
#include "omnidist/engine/schedule.hpp"
#include "omnidist/loss/yolo_loss.hpp"
#include "omnidist/model/yolo.hpp"

namespace omnidist::data {
class Loader;
class Dataset;
}

namespace omnidist::engine {

struct TrainSummary {
  std::string run_dir, last_ckpt, best_ckpt;
  int epochs_done = 0, best_epoch = -1;
  double best_fitness = -1e300;
  bool early_stopped = false;
  std::vector<double> final_train_losses;  ///< box, obj, cls, dist, height of the last epoch
};

/// Metrics a validation pass returns (loss-only until an evaluator is plugged in).
struct ValMetrics {
  std::vector<std::pair<std::string, double>> values;  ///< ordered, e.g. val/box ..., metrics/map50
  double fitness = 0;
};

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

  // State read and written by hooks.
  Config cfg;
  std::string run_dir;
  torch::Device device{torch::kCPU};
  model::Yolo model{nullptr};
  std::unique_ptr<ModelEma> ema;
  std::unique_ptr<torch::optim::Optimizer> optimizer;
  std::unique_ptr<loss::YoloLoss> criterion;
  std::unique_ptr<data::Loader> train_loader, val_loader;
  std::unique_ptr<Schedule> schedule;
  int epoch = 0, start_epoch = 0, epochs = 0, batches_per_epoch = 0;
  long global_iter = 0;       ///< optimizer-visible iteration count (ni in YOLOv7)
  long last_opt_step = -1;
  int accumulate = 1;
  int bad_steps = 0;
  double best_fitness = -1e300;
  int best_epoch = -1, epochs_without_improvement = 0;
  bool stop = false, early_stopped = false;
  torch::Tensor epoch_loss_sum;  ///< [5] running sum of loss items this epoch
  long epoch_steps = 0, epoch_images = 0;
  double epoch_seconds = 0;
  std::vector<double> phase_seconds;  ///< this epoch: data wait, forward, loss, backward, optimizer step
  ValMetrics last_val;
  std::vector<std::pair<std::string, double>> row;  ///< this epoch's results.csv row
  DistEnv dist;                         ///< rank and world size (1 process: rank 0 of 1)
  std::shared_ptr<ProcessGroup> pg;     ///< set when world_size > 1
  bool is_main() const { return dist.rank == 0; }

  /// Model used for validation and saving as "best": the EMA when on.
  model::Yolo eval_model();
  /// Loss-only validation over the val split (the default validator).
  ValMetrics validate_loss();
  ValMetrics run_validation();
  void save_checkpoint(const std::string& path);
  void load_checkpoint(const std::string& path);
  int nc() const { return nc_; }
  double d_max() const { return d_max_; }
  const std::vector<std::string>& class_names() const { return names_; }

 private:
  void setup(bool resume);
  void train_one_epoch();
  std::vector<std::shared_ptr<HookBase>> hooks_;
  ValidateFn validator_;
  int nc_ = 1;
  double d_max_ = 100;
  std::vector<std::string> names_;
  bool resume_ = false;
  bool channels_last_ = false;
};

/// Build the model a config describes (nc/d_max resolved already).
model::YoloOptions model_options_from_config(const Config& cfg, int nc, double d_max);

}  // namespace omnidist::engine
