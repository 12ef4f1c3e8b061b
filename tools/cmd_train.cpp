// `omnidist train`; its usage text (kUsage, below) is what `omnidist train --help` prints.
#include <spdlog/spdlog.h>

#include <filesystem>

#include "cli.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/core/logging.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/engine/run_checkpoint.hpp"
#include "omnidist/engine/trainer.hpp"

namespace {

int run_train(omnidist::cli::Args& a) {
  using namespace omnidist;
  const std::string cfg_path = a.get("config");
  const bool resume = a.flag("resume");
  const int nproc = a.get_int("nproc", 1);
  a.finish();
  if (nproc > 1) return cli::relaunch_workers(nproc);
  Config cfg = cfg_path.empty() ? Config::defaults(a.overrides()) : Config::load(cfg_path, a.overrides());
  // Paths in the experiment file are relative to that file (else to the
  // working directory, as before); the trainer stores them absolute.
  if (!cfg_path.empty())
    engine::absolutize_paths(cfg, {std::filesystem::absolute(cfg_path).parent_path().string(), ""}, a.overrides());
  if (int t = cfg.get<int>("threads"); t > 0) setup_threads(t);
  if (auto lvl = cfg.get<std::string>("log_level"); lvl != "info") setup_logging(lvl);
  engine::Trainer trainer(cfg, resume);
  auto s = trainer.train();
  spdlog::info("done: {} epochs, best epoch {} (fitness {:.5f}); checkpoints in {}", s.epochs_done, s.best_epoch + 1,
               s.best_fitness, s.run_dir);
  return 0;
}

const char* const kUsage = R"(omnidist train --config EXP.yaml [key=value ...] [--resume] [--nproc N]
Trains the model an experiment file describes. key=value overrides any config
key (configs/default.yaml lists every key), e.g. train.epochs=50 data.imgsz=640.
Writes <project>/<name>/: last.ckpt, best.ckpt, results.csv, results.png,
train.log, config.yaml (the resolved config).
  --resume    continue <project>/<name>/ from last.ckpt, exactly where it stopped
  --nproc N   data-parallel on N local processes (train.batch is the global batch)
)";
}  // namespace

OD_COMMAND(train, "train a model from a YAML experiment config (key=value overrides)", kUsage, run_train);
