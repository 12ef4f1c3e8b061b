// The public train(): the config `omnidist train --config FILE key=value`
// resolves (paths relative to the file, ranges checked, threads and log
// level applied), the engine's Trainer, and the callbacks as a user hook.
#include "omnidist/api/training.hpp"

#include <cstdlib>
#include <filesystem>

#include "omnidist/core/config.hpp"
#include "omnidist/core/config_ranges.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/engine/config_paths.hpp"
#include "omnidist/engine/hooks.hpp"
#include "omnidist/engine/trainer.hpp"

namespace omnidist {

namespace {

// Reads the epoch's metrics after the standard hooks (engine/train_hooks.cpp
// runs user hooks after them); a false answer stops the run.
class CallbackHook : public engine::HookBase {
 public:
  explicit CallbackHook(TrainCallbacks cb) : cb_(std::move(cb)) {}
  void after_epoch(engine::Trainer& t) override {
    if (!cb_.on_epoch_end || !t.is_main()) return;
    EpochInfo e;
    e.epoch = t.state().epoch;
    e.epochs = t.state().epochs;
    e.metrics = t.record().metrics.values();
    e.run_dir = t.run().dir;
    if (!cb_.on_epoch_end(e)) t.request_stop("stopping: on_epoch_end returned false");
  }

 private:
  TrainCallbacks cb_;
};

Config resolve_config(const std::string& path, const std::vector<std::string>& overrides) {
  Config cfg = path.empty() ? Config::defaults(overrides) : Config::load(path, overrides);
  if (!path.empty())
    engine::absolutize_paths(cfg, {std::filesystem::absolute(path).parent_path().string(), ""}, overrides);
  check_config_ranges(cfg);
  if (cfg.get<int>("distributed.nproc") > 1 && !std::getenv("WORLD_SIZE"))
    throw ConfigError("distributed.nproc", "train() runs in this process: use `omnidist train --nproc N` for several");
  return cfg;
}

}  // namespace

TrainResult train(const std::string& config, const std::vector<std::string>& overrides,
                  const TrainCallbacks& callbacks) {
  const Config cfg = resolve_config(config, overrides);
  apply_runtime(cfg);
  engine::Trainer trainer(cfg);
  if (callbacks.on_epoch_end) trainer.register_hook(std::make_shared<CallbackHook>(callbacks));
  const engine::TrainSummary s = trainer.train();
  TrainResult r;
  r.run_dir = s.run_dir;
  r.last_ckpt = s.last_ckpt;
  r.best_ckpt = s.best_ckpt;
  r.epochs_done = s.epochs_done;
  r.best_epoch = s.best_epoch;
  r.best_fitness = s.best_fitness;
  r.early_stopped = s.early_stopped;
  return r;
}

}  // namespace omnidist
