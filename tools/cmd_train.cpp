// `omnidist train`; `omnidist train --help` lists the flags declared below, then kMore.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cstdlib>
#include <filesystem>

#include "cli.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/core/config_ranges.hpp"
#include "omnidist/core/logging.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/engine/resume.hpp"
#include "omnidist/engine/config_paths.hpp"
#include "omnidist/engine/trainer.hpp"

namespace {

int run_train(omnidist::cli::Args& a) {
  using namespace omnidist;
  std::string cfg_path;
  bool resume = false;
  std::optional<int> nproc_flag;
  a.option("--config", cfg_path, "experiment file (without it: configs/default.yaml alone)");
  a.flag("--resume", resume,
         "continue a run exactly where it stopped: RUN_DIR (or its last.ckpt) as saved, else the newest unfinished "
         "run of the config's <project>/<name>");
  a.option("--nproc", nproc_flag, "data-parallel on N local processes (sets distributed.nproc; train.batch is the global batch)");
  // The flags Ultralytics users type, each just the override of its key.
  std::optional<std::string> data, project, name, weights, device;
  std::optional<int> epochs, imgsz, batch;
  a.option("--data", data, "DATASET.yaml (sets data.dataset)")->group("Shortcuts");
  a.option("--epochs", epochs, "sets train.epochs")->group("Shortcuts");
  a.option("--batch", batch, "sets train.batch")->group("Shortcuts");
  a.option("--imgsz", imgsz, "sets data.imgsz")->group("Shortcuts");
  a.option("--project", project, "sets project (the parent of run folders)")->group("Shortcuts");
  a.option("--name", name, "sets name (the run folder)")->group("Shortcuts");
  a.option("--weights", weights, "initial weights: a checkpoint or an official .pt dict (sets model.weights)")
      ->group("Shortcuts");
  a.option("--device", device, "auto | cpu | cuda | cuda:N (sets device)")->group("Shortcuts");
  a.operands("[RUN_DIR] overrides", "with --resume: the run folder to continue; key=value config overrides");
  a.parse();
  const auto& where = a.positionals();
  if (where.size() > 1 || (!where.empty() && !resume))
    throw Error("train: unexpected argument '" + where.back() + "' (a run folder goes with --resume; overrides are key=value)");
  std::vector<std::string> shortcuts;
  if (data) shortcuts.push_back("data.dataset=" + *data);
  if (epochs) shortcuts.push_back(fmt::format("train.epochs={}", *epochs));
  if (batch) shortcuts.push_back(fmt::format("train.batch={}", *batch));
  if (imgsz) shortcuts.push_back(fmt::format("data.imgsz={}", *imgsz));
  if (project) shortcuts.push_back("project=" + *project);
  if (name) shortcuts.push_back("name=" + *name);
  if (weights) shortcuts.push_back("model.weights=" + *weights);
  if (device) shortcuts.push_back("device=" + *device);
  // The shortcuts come first: a key=value word of the same key wins, as typed later.
  std::vector<std::string> ov = shortcuts, user = shortcuts;
  for (const auto& o : a.overrides()) ov.push_back(o);
  for (const auto& o : a.user_overrides()) user.push_back(o);
  if (nproc_flag) ov.push_back(fmt::format("distributed.nproc={}", *nproc_flag));  // --nproc is that key's override
  Config cfg;
  if (resume && !where.empty()) {  // that run, from its saved config
    if (!cfg_path.empty()) throw Error("train: --resume RUN_DIR continues the run's saved config; drop --config");
    cfg = engine::plan_resume_at(where.front(), user).cfg;
    for (const auto& o : a.runtime_overrides()) cfg.apply_override(o);
  } else {
    cfg = cfg_path.empty() ? Config::defaults(ov) : Config::load(cfg_path, ov);
    // Paths in the experiment file are relative to that file (else to the
    // working directory, as before); the trainer stores them absolute.
    if (!cfg_path.empty())
      engine::absolutize_paths(cfg, {std::filesystem::absolute(cfg_path).parent_path().string(), ""}, ov);
    if (resume) {
      cfg = engine::plan_resume_latest(cfg, user).cfg;
      for (const auto& o : a.runtime_overrides()) cfg.apply_override(o);
    }
  }
  if (nproc_flag) cfg.apply_override(fmt::format("distributed.nproc={}", *nproc_flag));
  check_config_ranges(cfg);  // the resumed config with its overrides, as Config::load checks a file
  const int nproc = cfg.get<int>("distributed.nproc");
  // Workers (or an external launcher's processes) carry WORLD_SIZE already.
  if (nproc > 1 && !std::getenv("WORLD_SIZE"))
    return cli::relaunch_workers(nproc, {"distributed.nproc=" + std::to_string(nproc)});
  apply_runtime(cfg);
  engine::Trainer trainer(cfg, resume);
  auto s = trainer.train();
  spdlog::info("done: {} epochs, best epoch {} (fitness {:.5f}); checkpoints in {}", s.epochs_done, s.best_epoch + 1,
               s.best_fitness, s.run_dir);
  return 0;
}

const char* const kMore = R"(
Trains the model an experiment file describes. key=value overrides any config
key (configs/default.yaml lists every key), e.g. train.epochs=50 data.imgsz=640;
--data/--epochs/--batch/--imgsz/--project/--name are shortcuts for six of them.
Writes <project>/<name>/ (a taken name becomes name2, name3, ... unless
train.exist_ok=true): last.ckpt, best.ckpt, results.csv, results.png,
train.log, config.yaml (the resolved config), events.out.tfevents.*
(TensorBoard), labels.jpg, train_batchN.jpg, val_batchN_labels/pred.jpg,
confusion_matrix.png, P/R/F1/PR curves and distance plots.
)";
}  // namespace

OD_COMMAND(train, "train a model from a YAML experiment config (key=value overrides)", kMore, run_train);
